#!/usr/bin/env bash
# raycurve's simulator against the two simulators users pick today, DineroIV 7 and pycachesim's C core,
# on real programs' traces: valgrind lackey of `gzip -9` and of a hash-table word count
# (PEERS_DIR/tools/wordfreq.c), and raycurve's own render trace. It builds the peers from PEERS_DIR (its
# build.sh), makes the traces once (kept in WORK_DIR/traces), runs every tool on the same traces and
# configurations (L1 32K/8/64 LRU alone, and with an L2 1M/8/64 LRU) RUNS times interleaved, checks that
# the counts agree, and prints medians of M accesses/s, cycles per access and the ratios; the whole
# result also goes to WORK_DIR/bench-peers.json.
#
# What is timed, and how the counts compare (PEERS_DIR/README.md gives the peers' semantics):
# - raycurve `simulate` (unclassified, the default) and `--classify`: simulate_seconds, the simulation
#   alone (the trace is read and parsed on a thread of its own alongside); set-partitioned on every CPU
#   (`--threads N --read-first`: the trace read and split by partition first, as pycachesim's driver
#   parses it first); and the whole run, reading the din text included (elapsed_seconds), and for the
#   lackey traces the whole run on lackey's own output.
# - pycachesim: its C loop alone (pcs_driver's simulate_seconds; the trace parsed first), in `matched`
#   mode (a write is a load then a store, so that a write hit updates LRU order as in raycurve and
#   DineroIV) and with write_allocate=0 below L1 (its write-backs then mark lines, as raycurve's do).
#   Its L1 and L2 misses must equal raycurve's.
# - DineroIV: the whole run (`-informat D`, the din text through its reader). Its L1 misses must equal
#   raycurve's; its L2 counts an L1 write-back as a write access that moves the line to MRU, so its L2
#   misses are shown, not checked.
# Cycles per access use the clock measured by a chain of dependent adds (perf's cycle counter is not on
# every host).
#
# usage: scripts/bench-peers.sh PEERS_DIR [WORK_DIR]     (e.g. scripts/bench-peers.sh ../shared/peers)
# env:   RUNS (default 5), RAYCURVE (default build/release/bin/raycurve)
set -euo pipefail
if [[ $# -lt 1 || ! -f $1/build.sh ]]; then
  echo "usage: scripts/bench-peers.sh PEERS_DIR [WORK_DIR]: PEERS_DIR holds the peers' build.sh" >&2
  exit 2
fi
peers=$(cd "$1" && pwd)
root=$(cd "$(dirname "$0")/.." && pwd)
work=${2:-/tmp/raycurve-bench-peers}
runs=${RUNS:-5}
raycurve=${RAYCURVE:-$root/build/release/bin/raycurve}
for tool in valgrind gcc gzip python3 awk; do
  command -v "$tool" >/dev/null || { echo "bench-peers: $tool is needed (bash scripts/setup.sh)" >&2; exit 1; }
done
[[ -x $raycurve ]] || { echo "bench-peers: no raycurve at $raycurve (build it, or set RAYCURVE)" >&2; exit 1; }
mkdir -p "$work/traces"
bin=$(bash "$peers/build.sh" "$work/peers" | tail -1)
cd "$work/traces"

# The clock: 2^30 dependent adds take 2^30 cycles.
if [[ ! -x clock ]]; then
  cat >clock.c <<'EOF'
#include <stdio.h>
#include <time.h>
int main(void) {
  struct timespec a, b;
  unsigned long x = 0, n = 1ul << 30;
  clock_gettime(CLOCK_MONOTONIC, &a);
  __asm__ volatile("1: add $1, %0\n dec %1\n jnz 1b" : "+r"(x), "+r"(n));
  clock_gettime(CLOCK_MONOTONIC, &b);
  printf("%.3f\n", (double)(1ul << 30) / ((b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec)) / 1e9);
  return x == 0;
}
EOF
  gcc -O1 -o clock clock.c
fi

# lackey of two real programs, its data lines (instruction fetches dropped where made: the peers skip
# them, and they are most of the text), valgrind's own lines kept. Then the same accesses as din.
if [[ ! -s input.txt ]]; then
  find /usr/include -name '*.h' | sort | xargs cat 2>/dev/null | head -c 2000000 >input.txt || true
fi
lackey() {  # NAME PROGRAM ARGS...
  local name=$1
  shift
  if [[ ! -s $name.lackey ]]; then
    echo "bench-peers: tracing $* with valgrind lackey" >&2
    valgrind --tool=lackey --trace-mem=yes --log-fd=3 "$@" 3>&1 1>/dev/null 2>/dev/null | grep -v '^I' >"$name.tmp"
    mv "$name.tmp" "$name.lackey"
  fi
  if [[ ! -s $name.din ]]; then
    awk '/^==/ { next }
         { split($2, f, ","); s = sprintf("%x", f[2])
           if ($1 == "L") print "r " f[1] " " s; else if ($1 == "S") print "w " f[1] " " s
           else if ($1 == "M") { print "r " f[1] " " s; print "w " f[1] " " s } }' "$name.lackey" >"$name.tmp"
    mv "$name.tmp" "$name.din"
  fi
}
head -c 1000000 input.txt >gzip-input.txt
lackey gzip gzip -9 -c gzip-input.txt
lackey wordfreq "$bin/wordfreq" input.txt
if [[ ! -s render.din ]]; then
  echo "bench-peers: tracing raycurve's render" >&2
  "$raycurve" render --scene engine --layout hilbert --filter trilinear --image 160,160 --trace render.tmp.din \
    --out render.png >/dev/null
  mv render.tmp.din render.din
fi

python3 - "$raycurve" "$bin" "$runs" "$work" <<'EOF'
import json, os, platform, re, statistics, subprocess, sys, time

raycurve, peers, runs, work = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
ghz = float(subprocess.run(["./clock"], capture_output=True, text=True, check=True).stdout)
configs = {
    "L1": [("L1", 32768, 8, 64)],
    "L1+L2": [("L1", 32768, 8, 64), ("L2", 1 << 20, 8, 64)],
}
traces = [("gzip", True), ("wordfreq", True), ("render", False)]


def pcs_def(levels, path):
    lines = [str(len(levels))]
    for i, (name, size, ways, line) in enumerate(levels):
        f = [f"name={name}", f"sets={size // (ways * line)}", f"ways={ways}", f"cl_size={line}",
             f"cl_bits={line.bit_length() - 1}", "replacement_policy_id=1", "write_back=1",
             f"write_allocate={1 if i == 0 else 0}"]
        if i + 1 < len(levels):
            f += [f"load_from={levels[i + 1][0]}", f"store_to={levels[i + 1][0]}"]
        lines.append(",".join(f))
    open(path, "w").write("\n".join(lines) + "\n")


def dinero_args(levels):
    a = []
    for i, (name, size, ways, line) in enumerate(levels):
        k = f"l{i + 1}-{'d' if i == 0 else 'u'}"
        a += [f"-{k}size", str(size), f"-{k}bsize", str(line), f"-{k}assoc", str(ways), f"-{k}repl", "l",
              f"-{k}walloc", "a", f"-{k}wback", "a"]
    return a + ["-l1-isize", "32k", "-l1-ibsize", "64", "-l1-iassoc", "8", "-informat", "D"]


def dinero_misses(text):
    out = {}
    for level in ("l1-dcache", "l2-ucache"):
        m = re.search(level + r"\n(?:.*\n)*? Demand Misses\s+(\d+)", text)
        if m:
            out["L1" if level.startswith("l1") else "L2"] = int(m.group(1))
    return out


def simulate(trace, levels, extra):
    cmd = [raycurve, "simulate", "--trace", trace, "--json"] + extra
    for name, size, ways, line in levels:
        cmd += ["--cache", f"{name}={size}:{ways}:{line}"]
    j = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    return j, {l["name"]: l["misses"] for l in j["levels"]}


rows = []
for trace, is_lackey in traces:
    din = f"{trace}.din"
    for cname, levels in configs.items():
        pcs_def(levels, "cache.def")
        times = {k: [] for k in ("plain", "classified", "threads", "whole", "whole_lackey", "pycachesim", "dinero")}
        counts = {}
        for r in range(runs):
            j, m = simulate(din, levels, ["--trace-format", "din", "--no-classify"])
            times["plain"].append(j["simulate_seconds"])
            times["whole"].append(j["elapsed_seconds"])
            accesses = j["trace_accesses"]
            counts["raycurve"] = m
            j, m = simulate(din, levels, ["--trace-format", "din", "--classify"])
            times["classified"].append(j["simulate_seconds"])
            if m != counts["raycurve"]:
                sys.exit(f"bench-peers: {trace} {cname}: classified and unclassified misses differ")
            # Set-partitioned on every CPU, the trace read (and split) first as pycachesim's is parsed.
            j, m = simulate(din, levels, ["--trace-format", "din", "--no-classify", "--read-first", "--threads",
                                          str(os.cpu_count())])
            times["threads"].append(j["simulate_seconds"])
            threads = j["threads"]["used"]
            if m != counts["raycurve"]:
                sys.exit(f"bench-peers: {trace} {cname}: {threads} threads count other than one")
            if is_lackey:
                j, m = simulate(f"{trace}.lackey", levels, ["--trace-format", "lackey", "--no-classify"])
                times["whole_lackey"].append(j["elapsed_seconds"])
                if m != counts["raycurve"] or j["trace_accesses"] != accesses:
                    sys.exit(f"bench-peers: {trace} {cname}: the lackey trace counts other than its din")
            p = json.loads(subprocess.run([f"{peers}/pcs_driver", "cache.def", din, "matched"], capture_output=True,
                                          text=True, check=True).stdout)
            times["pycachesim"].append(p["simulate_seconds"])
            counts["pycachesim"] = {l["name"]: l["MISS"] for l in p["levels"]}
            if p["trace_accesses"] != accesses:
                sys.exit(f"bench-peers: {trace}: pycachesim read {p['trace_accesses']} accesses, raycurve {accesses}")
            t0 = time.perf_counter()
            with open(din) as f:
                d = subprocess.run([f"{peers}/dineroIV"] + dinero_args(levels), stdin=f, capture_output=True,
                                   text=True, check=True).stdout
            times["dinero"].append(time.perf_counter() - t0)
            counts["dineroIV"] = dinero_misses(d)
        med = {k: statistics.median(v) for k, v in times.items() if v}
        rate = {k: accesses / v / 1e6 for k, v in med.items()}
        agree_pcs = counts["pycachesim"] == counts["raycurve"]
        agree_d4 = counts["dineroIV"].get("L1") == counts["raycurve"]["L1"]
        rows.append({"trace": trace, "config": cname, "accesses": accesses, "threads": threads, "median_seconds": med,
                     "m_accesses_per_s": rate, "cycles_per_access": {k: ghz * 1e3 / v for k, v in rate.items()},
                     "misses": counts, "counts_agree": {"pycachesim": agree_pcs, "dineroIV_L1": agree_d4}})

print(f"{runs} interleaved runs each, medians; clock {ghz:.2f} GHz (dependent adds); {platform.node()}")
print("M accesses/s (cycles per access of one core); ratios are raycurve's over the peer's; threads: "
      f"--threads {os.cpu_count()} --read-first (used: {', '.join(sorted({str(r['threads']) for r in rows}))})")
head = ("trace", "caches", "accesses", "simulate", "classified", "threads", "pycachesim", "x pcs", "x thr",
        "whole run", "lackey", "DineroIV", "x D4", "counts")
print("%-9s %-6s %10s %15s %15s %15s %15s %6s %6s %15s %15s %13s %6s  %s" % head)
for row in rows:
    r, c = row["m_accesses_per_s"], row["cycles_per_access"]
    cell = lambda k: f"{r[k]:6.0f} ({c[k]:5.1f})" if k in r else "-"
    agree = ("equal" if row["counts_agree"]["pycachesim"] else "PCS DIFFER") + \
        (", L1 = DineroIV" if row["counts_agree"]["dineroIV_L1"] else ", D4 L1 DIFFERS")
    print("%-9s %-6s %9.1fM %15s %15s %15s %15s %6.2f %6.2f %15s %15s %13s %6.2f  %s" % (
        row["trace"], row["config"], row["accesses"] / 1e6, cell("plain"), cell("classified"), cell("threads"),
        cell("pycachesim"), r["plain"] / r["pycachesim"], r["threads"] / r["pycachesim"], cell("whole"),
        cell("whole_lackey"), cell("dinero"), r["whole"] / r["dinero"], agree))
json.dump({"clock_ghz": ghz, "runs": runs, "host": platform.node(), "rows": rows},
          open(os.path.join(work, "bench-peers.json"), "w"), indent=2)
if not all(row["counts_agree"]["pycachesim"] and row["counts_agree"]["dineroIV_L1"] for row in rows):
    sys.exit("bench-peers: the counts disagree (above)")
EOF
