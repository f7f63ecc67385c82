#!/usr/bin/env bash
# Runs the README's shell snippets in order, as a new user would, so every
# one keeps working as written (issue 21). Each ```sh block must follow a tag:
#   <!-- readme: run -->                 run it; any failure fails the script
#   <!-- readme: run if PATH -->         run it when PATH (relative to the
#                                        checkout, e.g. ../shared/data) exists,
#                                        else skip it saying so
#   <!-- readme: background -->          start it in the background (a server)
#                                        and wait until `semmap health` answers
#   <!-- readme: skip: REASON -->        do not run it (REASON is printed)
# An untagged block is an error. Commands run from a scratch folder that
# links the checkout's files (build/, docs/, scripts/ ...), so what they
# write (models/, maps/, data/) stays out of the checkout; background jobs
# are stopped at the end.
#
#   scripts/readme_snippets.sh [--list] [README.md]
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
list=0
if [[ "${1:-}" == "--list" ]]; then list=1; shift; fi
readme=${1:-$repo/README.md}

# Extract the blocks: "TAG<TAB>REASON" lines, each followed by the block's
# lines prefixed with "|", and "END" after each block.
extract() {
  awk '
    /^<!-- readme: / {
      tag = $0; sub(/^<!-- readme: /, "", tag); sub(/ *-->.*$/, "", tag); pending = tag; next
    }
    /^```sh[ \t]*$/ {
      if (pending == "") { printf "UNTAGGED\t%d\n", NR; pending = "none" }
      else print "BLOCK\t" pending
      inblock = 1; pending = ""; next
    }
    /^```[ \t]*$/ { if (inblock) { print "END"; inblock = 0 } ; next }
    inblock { print "|" $0 }
    !/^[ \t]*$/ && !inblock { pending = "" }
  ' "$1"
}

blocks=$(extract "$readme")
if grep -q '^UNTAGGED' <<<"$blocks"; then
  grep '^UNTAGGED' <<<"$blocks" | while IFS=$'\t' read -r _ line; do
    echo "$readme:$line: a sh block without a <!-- readme: run|background|skip: why --> tag" >&2
  done
  exit 1
fi
if ((list)); then
  grep '^BLOCK' <<<"$blocks" | cut -f2
  exit 0
fi

# scratch/clone links the checkout's files; scratch/shared is the checkout's
# ../shared, so relative paths like ../shared/data mean what they mean there.
scratch=$(mktemp -d /tmp/semmap-readme.XXXXXX)
work=$scratch/clone
mkdir "$work"
for f in "$repo"/* "$repo"/.ci; do [[ -e "$f" ]] && ln -s "$f" "$work/$(basename "$f")"; done
[[ -e "$repo/../shared" ]] && ln -s "$(cd "$repo/../shared" && pwd)" "$scratch/shared"
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  rm -rf "$scratch"
}
trap cleanup EXIT

n=0 ran=0 skipped=0
script=""
mode=""
while IFS= read -r line; do
  case "$line" in
    BLOCK*) mode=${line#BLOCK$'\t'}; script=""; n=$((n + 1)) ;;
    END)
      case "$mode" in
        run)
          echo "== README snippet $n (run)"
          printf '%s\n' "$script" | sed 's/^/   /'
          (cd "$work" && bash -euo pipefail -c "$script") || { echo "README snippet $n failed" >&2; exit 1; }
          ran=$((ran + 1)) ;;
        background)
          echo "== README snippet $n (background)"
          printf '%s\n' "$script" | sed 's/^/   /'
          (cd "$work" && exec bash -c "$script") > "$work/background-$n.log" 2>&1 &
          pids+=($!)
          ok=0
          for _ in $(seq 1 100); do
            if (cd "$work" && build/client/semmap health >/dev/null 2>&1); then ok=1; break; fi
            if ! kill -0 "${pids[-1]}" 2>/dev/null; then break; fi
            sleep 0.3
          done
          if ((!ok)); then cat "$work/background-$n.log" >&2; echo "README snippet $n did not come up" >&2; exit 1; fi
          ran=$((ran + 1)) ;;
        "run if "*)
          path=${mode#run if }
          if [[ -e "$work/$path" ]]; then
            echo "== README snippet $n (run: $path is present)"
            printf '%s\n' "$script" | sed 's/^/   /'
            (cd "$work" && bash -euo pipefail -c "$script") || { echo "README snippet $n failed" >&2; exit 1; }
            ran=$((ran + 1))
          else
            echo "== README snippet $n skipped: $path is absent"
            skipped=$((skipped + 1))
          fi ;;
        skip:*)
          echo "== README snippet $n skipped:${mode#skip:}"
          skipped=$((skipped + 1)) ;;
        *) echo "README snippet $n: unknown tag '$mode' (run, background, skip: why)" >&2; exit 1 ;;
      esac ;;
    \|*) script+="${line#|}"$'\n' ;;
  esac
done <<<"$blocks"
echo "README snippets: $ran run, $skipped skipped"
