#!/usr/bin/env bash
# Lists what the runtime image needs for the given binaries, from the
# binaries themselves (ldd), so the runtime stage never drifts from the
# build: the Debian packages that own their shared libraries go to stdout,
# one per line; libraries no package owns (our own, e.g. libsemmap_map.so)
# are copied into DIR when `--copy-unowned DIR` is given, else named on
# stderr. Fails when a library cannot be found at all.
#
#   docker/runtime-packages.sh [--copy-unowned DIR] BINARY...
set -euo pipefail

copy_dir=""
if [ "${1:-}" = "--copy-unowned" ]; then
  copy_dir=$2
  shift 2
  mkdir -p "$copy_dir"
fi
[ $# -gt 0 ] || { echo "usage: $0 [--copy-unowned DIR] BINARY..." >&2; exit 2; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for b in "$@"; do ldd "$b"; done > "$tmp/ldd"
if grep -q "not found" "$tmp/ldd"; then
  echo "runtime-packages: libraries not found:" >&2
  grep "not found" "$tmp/ldd" | sort -u >&2
  exit 1
fi
awk '$2 == "=>" && $3 ~ /^\// {print $3}' "$tmp/ldd" | sort -u > "$tmp/libs"

# Debian 12 is usr-merged: ldd may say /lib/... where dpkg recorded
# /usr/lib/... (or the other way round), and libraries are often symlinks,
# so every library is looked up under each spelling of its path and of its
# resolved path. One grep over dpkg's file lists instead of a dpkg -S per
# library (seconds instead of minutes).
while read -r lib; do
  for p in "$lib" "$(readlink -f "$lib")"; do
    case "$p" in
      /usr/*) printf '%s\t%s\n%s\t%s\n' "$lib" "$p" "$lib" "${p#/usr}" ;;
      *) printf '%s\t%s\n%s\t%s\n' "$lib" "$p" "$lib" "/usr$p" ;;
    esac
  done
done < "$tmp/libs" > "$tmp/spellings"
cut -f2 "$tmp/spellings" | sort -u > "$tmp/paths"
grep -HxF -f "$tmp/paths" /var/lib/dpkg/info/*.list 2>/dev/null |
  sed -e 's|^/var/lib/dpkg/info/||' -e 's|\.list:|\t|' > "$tmp/owners" || true

# owners: "package[:arch]<TAB>path"; join back to the ldd name.
awk -F'\t' 'NR == FNR { owner[$2] = $1; next }
            ($2 in owner) { pkg = owner[$2]; sub(/:.*/, "", pkg); found[$1] = pkg }
            { seen[$1] = 1 }
            END { for (l in seen) print l "\t" (l in found ? found[l] : "") }' \
  "$tmp/owners" "$tmp/spellings" > "$tmp/result"

awk -F'\t' '$2 != "" {print $2}' "$tmp/result" | sort -u
awk -F'\t' '$2 == "" {print $1}' "$tmp/result" | sort -u | while read -r lib; do
  if [ -n "$copy_dir" ]; then
    cp -L "$lib" "$copy_dir/"
  else
    echo "runtime-packages: $lib belongs to no package (copy it into the image)" >&2
  fi
done
