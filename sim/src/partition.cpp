#include "raycurve/sim/partition.hpp"

#include <algorithm>
#include <bit>
#include <utility>

#include "raycurve/sim/error.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace raycurve::sim {

namespace {

void relax() {
#if defined(__x86_64__)
  _mm_pause();
#endif
}

// Waits for `value` to change from `seen` (or, for done counts, to reach it): a short spin, since a
// block takes tens of microseconds and a sleeping thread takes as long to wake, then a wait in the
// kernel.
template <class T, class Ready>
void await(const std::atomic<T>& value, Ready ready) {
  for (int i = 0; i < 100000; ++i) {
    if (ready(value.load(std::memory_order_acquire))) return;
    relax();
  }
  for (T v = value.load(std::memory_order_acquire); !ready(v); v = value.load(std::memory_order_acquire))
    value.wait(v, std::memory_order_acquire);
}

}  // namespace

PartitionPlan plan_partitions(const std::vector<LevelSpec>& levels, const HierarchyOptions& options,
                              uint32_t asked) {
  PartitionPlan plan;
  if (asked <= 1) return plan;
  if (options.classify_misses) {
    plan.reason = "miss classification's fully associative shadow spans every set";
    return plan;
  }
  if (options.sample_every != 1) {
    plan.reason = "set sampling picks sets of its own";
    return plan;
  }
  uint32_t p = std::bit_floor(asked);
  if (p < asked) plan.reason = "partitions come in powers of two";
  for (; p > 1; p /= 2) {
    const std::string why = partition_refusal(levels, p);
    if (why.empty()) break;
    plan.reason = why;
  }
  plan.threads = p;
  if (p == asked) plan.reason.clear();
  return plan;
}

PartitionedHierarchy::PartitionedHierarchy(const std::vector<LevelSpec>& levels, HierarchyOptions options,
                                           uint32_t threads) {
  options.partitions = threads;
  options.partition = 0;
  parts_.resize(threads);
  parts_[0] = std::make_unique<Hierarchy>(levels, options);  // throws SpecError for what cannot be so
  gathered_.reserve(kGather);
  errors_.resize(threads);
  splits_.resize(size_t{threads} * threads);
  // A share is at most ceil(kPiece / P) records, and a partition may get all of them (and the records
  // spanning lines, which go to every partition, are among them).
  for (Split& s : splits_) s.to.resize((kPiece + threads - 1) / threads);
  data_.resize(threads);
  control_.resize(threads);
  counts_.resize(size_t{threads} * (threads + 8));
  // Each thread makes its own partition: its state then comes from that thread's malloc arena, apart
  // from the others' (two partitions' counts on one cache line, written at every miss by two cores, made
  // two threads slower than one).
  for (uint32_t k = 1; k < threads; ++k)
    threads_.emplace_back([this, k, levels, options]() mutable {
      options.partition = k;
      try {
        parts_[k] = std::make_unique<Hierarchy>(levels, options);
      } catch (...) {
        errors_[k] = std::current_exception();
      }
      done_.fetch_add(1, std::memory_order_acq_rel);
      done_.notify_one();
      work(k);
    });
  const uint32_t others = threads - 1;
  await(done_, [others](uint32_t d) { return d == others; });
  for (std::exception_ptr& e : errors_)
    if (e) {
      const std::exception_ptr error = e;
      stop();
      std::rethrow_exception(error);
    }
}

void PartitionedHierarchy::stop() {
  stop_ = true;
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  for (std::thread& t : threads_) t.join();
  threads_.clear();
}

PartitionedHierarchy::~PartitionedHierarchy() {
  stop();
}

uint64_t PartitionedHierarchy::where(const Access& a) const {
  const uint64_t parts = parts_.size();
  if (a.kind == AccessKind::instruction) return parts + 1;
  const Hierarchy& h = *parts_[0];
  const uint64_t first = a.address >> h.top_shift_, last = (a.address + (a.size - 1)) >> h.top_shift_;
  const bool is_data = a.kind <= AccessKind::write;
  if ((is_data && (first != last || a.size == 0)) || (!is_data && a.size == 0)) [[unlikely]]
    return parts;
  return h.partition_of(first);
}

void PartitionedHierarchy::step(size_t k) {
  const size_t parts = parts_.size();
  const size_t share = (block_size_ + parts - 1) / parts;
  const size_t begin = std::min(block_size_, k * share), end = std::min(block_size_, begin + share);
  Split* const out = &splits_[k * parts];
  for (size_t j = 0; j < parts; ++j) out[j].count = 0;
  uint64_t data = 0, control = 0;
  // For two partitions the counts stay in registers (a count in memory, read and written for each
  // record, chained them through store forwarding), and a record goes to its partition's array by a
  // select, not a branch.
  const auto split = [&](auto two) {
    constexpr bool Two = decltype(two)::value;
    size_t n0 = 0, n1 = 0;
    // Past two partitions the counts are this thread's row of counts_ (rows 64 bytes or more apart).
    size_t* const many = Two ? nullptr : &counts_[k * (parts + 8)];
    if (!Two) std::fill(many, many + parts, size_t{0});
    Access* const o0 = out[0].to.data();
    Access* const o1 = out[parts > 1 ? 1 : 0].to.data();
    for (size_t i = begin; i < end; ++i) {
      const Access& a = block_[i];
      const uint64_t j = where(a);
      if (j > parts) continue;  // an instruction fetch
      const bool is_data = a.kind <= AccessKind::write;
      data += is_data;
      control += !is_data;
      if (j == parts) [[unlikely]] {  // every partition's
        if constexpr (Two) {
          o0[n0++] = a;
          o1[n1++] = a;
        } else {
          for (size_t p = 0; p < parts; ++p) out[p].to[many[p]++] = a;
        }
        continue;
      }
      if constexpr (Two) {
        Access* const to = j ? o1 + n1 : o0 + n0;
        *to = a;
        n1 += j;
        n0 += 1 - j;
      } else {
        out[j].to[many[j]++] = a;
      }
    }
    if constexpr (Two) {
      out[0].count = n0;
      out[1].count = n1;
    } else {
      for (size_t j = 0; j < parts; ++j) out[j].count = many[j];
    }
  };
  if (parts == 2)
    split(std::true_type{});
  else
    split(std::false_type{});
  data_[k] = data;
  control_[k] = control;
  // Every share split, then this partition's records of each, in the order of the shares.
  split_.fetch_add(1, std::memory_order_acq_rel);
  split_.notify_all();
  const uint32_t all = uint32_t(parts);
  await(split_, [all](uint32_t d) { return d == all; });
  for (size_t from = 0; from < parts; ++from) {
    const Split& s = splits_[from * parts + k];
    parts_[k]->records_here(s.to.data(), s.count, nullptr);
  }
}

void PartitionedHierarchy::run_spans() {
  flush();
  if (!threads_.empty()) {
    spanned_ = true;
    done_.store(0, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);
    generation_.notify_all();
  }
  std::exception_ptr error;
  try {
    parts_[0]->records_here(spans_[0].data(), spans_[0].size(), nullptr);
  } catch (...) {
    error = std::current_exception();
  }
  if (!threads_.empty()) {
    const uint32_t others = uint32_t(threads_.size());
    await(done_, [others](uint32_t d) { return d == others; });
    spanned_ = false;
  }
  for (std::exception_ptr& e : errors_)
    if (e) {
      if (!error) error = e;
      e = nullptr;
    }
  if (error) std::rethrow_exception(error);
}

void PartitionedHierarchy::arrange(std::vector<Access>& block, std::vector<uint64_t>& info) {
  const size_t parts = parts_.size();
  arranged_n_.assign(parts + 2, 0);
  uint64_t data = 0;
  for (const Access& a : block) {
    ++arranged_n_[where(a)];
    data += a.kind <= AccessKind::write;
  }
  const uint64_t every = arranged_n_[parts], fetches = arranged_n_[parts + 1];
  info.assign(parts + 4, 0);
  for (size_t j = 0; j < parts; ++j) info[j + 1] = info[j] + arranged_n_[j] + every;
  info[parts + 1] = data;
  info[parts + 2] = block.size() - data - fetches;
  info[parts + 3] = fetches;
  arranged_.resize(info[parts]);
  for (size_t j = 0; j < parts; ++j) arranged_n_[j] = info[j];  // where each group's next record goes
  for (const Access& a : block) {
    const uint64_t j = where(a);
    if (j < parts)
      arranged_[arranged_n_[j]++] = a;
    else if (j == parts)
      for (size_t k = 0; k < parts; ++k) arranged_[arranged_n_[k]++] = a;
  }
  block.swap(arranged_);
}

uint64_t PartitionedHierarchy::records_arranged(const std::vector<Access>& block,
                                                const std::vector<uint64_t>& info, uint64_t* control,
                                                uint64_t* fetches) {
  const size_t parts = parts_.size();
  spans_.resize(parts);
  for (size_t j = 0; j < parts; ++j)
    spans_[j] = std::span<const Access>(block.data() + info[j], info[j + 1] - info[j]);
  run_spans();
  if (control) *control += info[parts + 2];
  if (fetches) *fetches += info[parts + 3];
  return info[parts + 1];
}

void PartitionedHierarchy::work(size_t k) {
  uint64_t seen = 0;
  for (;;) {
    await(generation_, [seen](uint64_t g) { return g != seen; });
    seen = generation_.load(std::memory_order_acquire);
    if (stop_) return;
    try {
      if (spanned_)
        parts_[k]->records_here(spans_[k].data(), spans_[k].size(), nullptr);
      else
        step(k);
    } catch (...) {
      errors_[k] = std::current_exception();
    }
    done_.fetch_add(1, std::memory_order_acq_rel);
    done_.notify_one();
  }
}

uint64_t PartitionedHierarchy::run(const Access* records, size_t n, uint64_t* control) {
  if (threads_.empty()) return parts_[0]->records(records, n, control);
  uint64_t data = 0;
  for (size_t at = 0; at < n; at += kPiece) {
    block_ = records + at;
    block_size_ = std::min(kPiece, n - at);
    split_.store(0, std::memory_order_relaxed);
    done_.store(0, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);  // publishes the piece
    generation_.notify_all();
    std::exception_ptr error;
    try {
      step(0);
    } catch (...) {
      error = std::current_exception();
    }
    const uint32_t others = uint32_t(threads_.size());
    await(done_, [others](uint32_t d) { return d == others; });
    for (std::exception_ptr& e : errors_)
      if (e) {
        if (!error) error = e;
        e = nullptr;
      }
    if (error) std::rethrow_exception(error);
    for (size_t k = 0; k < parts_.size(); ++k) {
      data += data_[k];
      if (control) *control += control_[k];
    }
  }
  return data;
}

void PartitionedHierarchy::gather(uint64_t address, uint32_t size, AccessKind kind) {
  Access& a = gathered_.emplace_back();
  a.address = address;
  a.size = size;
  a.kind = kind;
  if (gathered_.size() == kGather) flush();
}

void PartitionedHierarchy::flush() {
  if (gathered_.empty()) return;
  run(gathered_.data(), gathered_.size(), nullptr);
  gathered_.clear();
}

void PartitionedHierarchy::access(uint64_t address, uint32_t size, bool write) {
  gather(address, size, write ? AccessKind::write : AccessKind::read);
}

void PartitionedHierarchy::reads(const uint64_t* addresses, size_t n, uint32_t size) {
  for (size_t i = 0; i < n; ++i) gather(addresses[i], size, AccessKind::read);
}

uint64_t PartitionedHierarchy::records(const Access* records, size_t n, uint64_t* control) {
  flush();
  return run(records, n, control);
}

void PartitionedHierarchy::copy_back(uint64_t address, bool all) {
  gather(address, all ? 0 : 1, AccessKind::copy_back);
}

void PartitionedHierarchy::invalidate(uint64_t address, bool all) {
  gather(address, all ? 0 : 1, AccessKind::invalidate);
}

LevelStats PartitionedHierarchy::stats(size_t level) {
  flush();
  LevelStats sum;
  for (const std::unique_ptr<Hierarchy>& h : parts_) sum += h->stats(level);
  return sum;
}

void PartitionedHierarchy::reset_counts() {
  flush();
  for (const std::unique_ptr<Hierarchy>& h : parts_) h->reset_counts();
}

}  // namespace raycurve::sim
