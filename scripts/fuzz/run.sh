#!/usr/bin/env bash
# Guided fuzzing of every cargo-fuzz target in fuzz/, one after the other, one job each, then
# docs/report/fuzz.json for `ffp report` (section 6).
#
#   scripts/fuzz/run.sh SECONDS [TARGET...]
#
# SECONDS: libFuzzer's -max_total_time per target. TARGETs default to every target of
# `cargo fuzz list`; naming some reruns only those and keeps the other rows of the JSON.
# Each target grows fuzz/corpus/<target>/ (seeded and committed), which is then minimized with
# `cargo fuzz cmin`, so rerunning is safe: the corpus only gains inputs that add coverage.
# A crash stops that target (libFuzzer's way), is counted, and its input stays in
# fuzz/artifacts/<target>/ (ignored by git) for you to turn into a test.
#
# Needs cargo-fuzz (`cargo install cargo-fuzz --locked`) and python3. Runs on the stable toolchain:
# RUSTC_BOOTSTRAP=1 lets cargo-fuzz pass its unstable sanitizer flags. The log of each run is
# fuzz/target/logs/<target>.log. FUZZ_MAX_LEN (default 4096) and FUZZ_RSS_MB (2048) override the
# input size and memory caps.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)

if [[ $# -lt 1 || ! $1 =~ ^[0-9]+$ || $1 -lt 1 ]]; then
    sed -n '2,/^set /p' "$0" | sed '$d; s/^# \{0,1\}//' >&2
    exit 2
fi
seconds=$1
shift

export RUSTC_BOOTSTRAP=1
max_len=${FUZZ_MAX_LEN:-4096}
rss_mb=${FUZZ_RSS_MB:-2048}
options="-max_len=$max_len -rss_limit_mb=$rss_mb -timeout=10 -jobs=1 -workers=1 -print_final_stats=1"
cd fuzz
if [[ $# -gt 0 ]]; then
    targets=("$@")
else
    mapfile -t targets < <(cargo fuzz list)
fi
commit=$(git -C "$root" rev-parse HEAD)
if [[ -n $(git -C "$root" status --porcelain --untracked-files=no) ]]; then
    commit="$commit (with uncommitted changes)"
fi
mkdir -p target/logs
for t in "${targets[@]}"; do
    cargo fuzz build "$t" >&2
done

rows=()
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t" "artifacts/$t"
    log="target/logs/$t.log"
    before=$(find "artifacts/$t" -type f | wc -l)
    date=$(date -u +%Y-%m-%dT%H:%M:%SZ)
    echo "== $t: ${seconds}s" >&2
    start=$(date +%s)
    set +e
    # shellcheck disable=SC2086
    cargo fuzz run "$t" "corpus/$t" -- -max_total_time="$seconds" $options >"$log" 2>&1
    status=$?
    set -e
    # With -jobs, libFuzzer's child logs to ./fuzz-0.log (the parent copies it into $log).
    rm -f fuzz-[0-9]*.log
    elapsed=$(($(date +%s) - start))
    after=$(find "artifacts/$t" -type f | wc -l)
    crashes=$((after - before))
    if [[ $status -ne 0 && $crashes -eq 0 ]]; then
        # A failure that left no input (a build error, say): not a fuzzing result.
        echo "$t: cargo fuzz run failed with status $status; see fuzz/$log" >&2
        tail -20 "$log" >&2
        exit 1
    fi
    note=""
    if [[ $crashes -gt 0 ]]; then
        note="stopped at a crash: $(ls -t "artifacts/$t" | head -1) (see fuzz/$log)"
    fi
    echo "== $t: minimizing the corpus" >&2
    cargo fuzz cmin "$t" "corpus/$t" -- -max_len="$max_len" -rss_limit_mb="$rss_mb" -timeout=10 \
        >"target/logs/$t.cmin.log" 2>&1
    files=$(find "corpus/$t" -type f | wc -l)
    bytes=$(find "corpus/$t" -type f -printf '%s\n' | awk '{s += $1} END {print s + 0}')
    rows+=("$(python3 - "$log" "$t" "$elapsed" "$crashes" "$files" "$bytes" "$date" "$commit" "$note" <<'EOF'
import json, re, sys
log, target, elapsed, crashes, files, size, date, commit, note = sys.argv[1:]
text = open(log, errors="replace").read()
def stat(name):
    m = re.findall(r"stat::%s:\s*(\d+)" % name, text)
    return int(m[-1]) if m else None
cov = re.findall(r"^#\d+\s+\S+\s+cov: (\d+) ft: (\d+)", text, re.M)
execs = stat("number_of_executed_units")
if execs is None:
    runs = re.findall(r"^#(\d+)\s", text, re.M)
    execs = int(runs[-1]) if runs else 0
done = re.findall(r"Done (\d+) runs in (\d+) second", text)
print(json.dumps({
    "target": target, "seconds": int(done[-1][1]) if done else int(elapsed), "executions": execs,
    "coverage": int(cov[-1][0]) if cov else None, "features": int(cov[-1][1]) if cov else None,
    "crashes": int(crashes), "corpus_files": int(files), "corpus_bytes": int(size),
    "date": date, "commit": commit, "note": note or None,
}))
EOF
)")
    echo "== $t: $(tail -1 <<<"${rows[-1]}")" >&2
done

out="$root/docs/report/fuzz.json"
machine=$(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ *//' || true)
fuzzer="libFuzzer via $(cargo fuzz --version), $(rustc --version) with RUSTC_BOOTSTRAP=1, one job"
rows_file=target/logs/rows.jsonl
printf '%s\n' "${rows[@]}" >"$rows_file"
python3 - "$out" "$machine" "$fuzzer" "$options" "$rows_file" <<'EOF'
import json, os, sys
out, machine, fuzzer, options, rows_file = sys.argv[1:]
new = [json.loads(l) for l in open(rows_file) if l.strip()]
old = json.load(open(out)) if os.path.exists(out) else {}
rows = {r["target"]: r for r in old.get("targets", [])}
for r in new:
    rows[r["target"]] = r
doc = {
    "machine": machine,
    "fuzzer": fuzzer,
    "options": options + " -max_total_time=SECONDS",
    "targets": sorted(rows.values(), key=lambda r: (r["target"] == "parse_numbers", r["target"])),
    "not_fuzzed": old.get("not_fuzzed") or [
        "the TIFF-stack and OME-Zarr readers of the data issue: not written yet, so there is "
        "nothing to fuzz; each needs a target here when it lands",
    ],
    "notes": old.get("notes", []),
}
with open(out, "w") as f:
    json.dump(doc, f, indent=2)
    f.write("\n")
print(out)
EOF
