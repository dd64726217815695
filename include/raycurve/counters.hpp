// Hardware and software performance counters: libpfm4 names and encodes the events, perf_event_open
// counts them for the calling thread, in user space only.
//
// What we compare with the simulator is named by a key (l1d_demand_misses, l1d_fills, l2_demand_misses,
// l2_fills, l2_prefetch_requests, instructions, cycles, dtlb_misses) and mapped onto real events by one
// table per PMU family, each key with candidate event strings tried in order on the PMU libpfm detects.
// Without a matching table the generic perf cache events stand in, marked generic. Events are encoded with
// pfm_get_os_event_encoding (PFM_OS_PERF_EVENT_EXT) and the full string libpfm returns is kept.
//
// Groups hold at most as many events as the PMU has general counters; each is read with GROUP | ID |
// TOTAL_TIME_ENABLED | TOTAL_TIME_RUNNING. A count whose time running fell short of time enabled
// (multiplexed) or that is zero where it cannot be is flagged, never scaled. Every failure has its own
// readable reason: no PMU, not permitted (with perf_event_paranoid), event unknown to libpfm, group that
// cannot be scheduled. Software events (task-clock, page-faults, context-switches, cpu-migrations) go
// through the same code, so the plumbing is exercised on every machine.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace raycurve {

struct EventChoice {
  std::string key;       // what it measures, e.g. "l1d_demand_misses"
  std::string request;   // the string given to libpfm
  std::string encoded;   // the full event string libpfm returned (empty when encoding failed)
  bool generic = false;  // a generic perf event standing in for a PMU-specific one
};

struct PmuInfo {
  std::string name, description;  // libpfm's, e.g. "amd64_fam19h_zen3"
  int counters = 0, fixed_counters = 0;
};

// The libpfm view of this machine. Throws nothing: when libpfm cannot initialise, pmu is empty and
// `reason` says why.
struct CounterSupport {
  std::string libpfm_version;
  std::optional<PmuInfo> pmu;         // the core PMU libpfm detected, if any
  std::string family;                 // the event table chosen: "intel_core", "amd_zen3", ... or "generic"
  std::vector<EventChoice> hardware;  // the table's events, encoded (or not) for this PMU
  std::string reason;                 // why hardware counting is impossible, empty when it may work
};
CounterSupport counter_support();

// The tables, for inspection and tests: family -> PMU names it covers.
struct EventTableInfo {
  std::string family;
  std::vector<std::string> pmus;
  std::vector<std::pair<std::string, std::vector<std::string>>> events;  // key -> candidates
};
const std::vector<EventTableInfo>& event_tables();

inline const std::vector<std::string> kSoftwareEvents = {"task-clock", "page-faults", "context-switches",
                                                         "cpu-migrations"};

struct CounterValue {
  std::string key, event;
  uint64_t value = 0, time_enabled = 0, time_running = 0;
  // What the same group counted around an empty region, already subtracted from value (0: none measured).
  uint64_t empty_region = 0;
  std::vector<std::string> flags;  // "multiplexed", "not_counted", "zero", "below_empty_region"
  bool generic = false;
};

// key + libpfm event string, per event of a group.
using EventList = std::vector<std::pair<std::string, std::string>>;

// The software events as a group's event list.
EventList software_events();

// The events of the PMU's table that libpfm could encode, as a group's event list: those of `keys` in
// that order (empty: the table's order), at most as many as the PMU has counters (4 when it does not
// say). Empty when hardware counting is impossible (support.reason).
EventList hardware_events(const CounterSupport& support, const std::vector<std::string>& keys = {});
// The group size that hardware_events() keeps to.
size_t hardware_counter_limit(const CounterSupport& support);

// One perf_event group: the first event leads. Opening failures are kept as a reason, not thrown.
class CounterGroup {
 public:
  // max_events: the PMU's counters (0: no limit, as for software events).
  explicit CounterGroup(const EventList& events, size_t max_events = 0);
  ~CounterGroup();
  CounterGroup(CounterGroup&&) noexcept;
  CounterGroup& operator=(CounterGroup&&) noexcept;
  CounterGroup(const CounterGroup&) = delete;
  CounterGroup& operator=(const CounterGroup&) = delete;

  bool ok() const { return reason_.empty(); }
  const std::string& reason() const { return reason_; }

  // Reset and enable the whole group; disable it. False when the kernel refused (the group is then not
  // counting, and a read says so).
  bool start();
  bool stop();
  // Reads the group (ok() only). Costs one read() system call.
  std::vector<CounterValue> read() const;
  // The same read without building anything: one count per event (in the order given) into `values`,
  // which must hold size() entries. False when the read failed or came back incomplete. No allocation.
  bool read_raw(uint64_t* values, uint64_t& time_enabled, uint64_t& time_running) const;
  size_t size() const { return members_.size(); }
  // Reads the running counts from user space with rdpmc where the kernel allows it for every event of
  // the group (hardware events on x86 with perf_event_mmap_page.cap_user_rdpmc): no system call, tens of
  // nanoseconds instead of a read() (about 1 us on a VM, where a null system call costs that). False when
  // any event is not readable so (software events, a disabled or descheduled group, no rdpmc): then use
  // read_raw(). No allocation.
  bool read_user(uint64_t* values) const;
  bool user_readable() const { return !pages_.empty(); }

  // What measuring costs: the group started, stopped and read around nothing, `repetitions` times; per
  // event the smallest count (the rest is noise above it). ok() only.
  std::vector<CounterValue> measure_empty(int repetitions = 5);

  // What reading the started group costs here, in microseconds a read: the median of `reads` timed reads
  // through read_raw(), and through read_user() where the kernel allows it (otherwise absent). Under a
  // hypervisor that traps the counters both can cost tens of microseconds (docs/measurements.md). ok() only;
  // starts the group if it was not, and leaves it counting.
  struct ReadCost {
    double read_us = 0;
    std::optional<double> user_us;
    int reads = 0;
  };
  ReadCost measure_read_cost(int reads = 25);

 private:
  struct Member {
    std::string key, event;
    int fd = -1;
    uint64_t id = 0;
    bool must_count = false;  // zero would be impossible for any real work (cycles, instructions, clock)
    bool generic = false;
  };
  std::vector<Member> members_;
  mutable std::vector<uint64_t> buffer_;
  std::vector<void*> pages_;  // one mapped perf_event_mmap_page per member, when all have cap_user_rdpmc
  void unmap();               // nr, time_enabled, time_running, then (value, id) per member
  std::string reason_;
};

// Counts minus what the same group counted around an empty region (matched by key); a count below the
// empty region's becomes 0 and is flagged "below_empty_region". The amount subtracted is kept.
std::vector<CounterValue> subtract_empty(std::vector<CounterValue> measured,
                                         const std::vector<CounterValue>& empty);

// The repetitions of one measurement (each one group read, empty region subtracted) as a report's
// `measured`: per event the median value over the repetitions, with every flag any repetition raised.
// A group that stopped counting in any repetition (an event not counted: descheduled, disabled, or a
// failed read or start), or repetitions that disagree on their events, give no measurement at all, only
// the reason: counts from some repetitions and not others would not be comparable.
struct MeasuredSummary {
  nlohmann::json measured;  // null when there is no trustworthy measurement
  std::string reason;       // why, when null
};
MeasuredSummary summarize_repetitions(const std::vector<std::vector<CounterValue>>& repetitions);

// Why perf_event_open failed, in words, for an errno (perf_event_paranoid read when relevant).
std::string explain_open_error(int err, const std::string& event);

// Measurement facts that decide whether counts can be trusted and compared.
struct ProtocolFacts {
  std::string kernel, transparent_hugepages, nmi_watchdog;
  // "on (randomize_va_space 2)", "off (randomize_va_space 0)", "off for this process (ADDR_NO_RANDOMIZE)"
  // or "unknown". Where code and data sit changes measured L1 misses from process to process (the L1's
  // sets and way prediction follow addresses), so counts are comparable across runs only without it.
  std::string address_randomization;
  std::optional<int> perf_event_paranoid;
  bool hypervisor = false;
  int pinned_cpu = -1;  // after pin_to_current_cpu()
};
ProtocolFacts protocol_facts();
// Whether this process runs with its addresses randomized (ASLR on for it).
bool addresses_randomized();
// Runs this program again, the same command line, with address randomization off for it (the personality
// flag ADDR_NO_RANDOMIZE, which the new image keeps), so that code, stacks and volumes sit at the same
// addresses in every run. Returns at once where randomization is already off; otherwise does not return,
// or throws InputError saying why it could not.
void run_again_with_fixed_addresses();
// Pins the calling thread to the CPU it runs on now; returns that CPU (-1 when it could not).
int pin_to_current_cpu();

// What reading the measuring loops' groups costs here: `{software, hardware}`, each `{events, reads,
// read_us, user_us}` (CounterGroup::measure_read_cost; user_us null where rdpmc is not allowed), or
// `{reason}` for a group that cannot open (hardware without a PMU). `hardware` the events measured.
nlohmann::json read_costs(const CounterSupport& counters, const EventList& hardware);

nlohmann::json to_json(const CounterSupport& s);
nlohmann::json to_json(const ProtocolFacts& p);
nlohmann::json to_json(const CounterValue& v);

}  // namespace raycurve
