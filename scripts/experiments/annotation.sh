#!/bin/bash
# The kitchen figures of docs/annotation.md (frames 0-499 of the 7-Scenes
# kitchen; the shared labels are the ground truth).
#
# TABLES=propagations: docs/annotation/kitchen-ops.json run with each
#   propagation (seeds, map, seeds+map), `semmap annotate --eval`.
# TABLES=offset: what the colour image's offset costs a colour grow. One
#   colour grow per seed (mugs and chairs, in the depth grid), run on the
#   seed's own frame at colour offsets DX in 0..-20, DY in 0..-15 (step 5);
#   precision and IoU of the seed's class on that frame.
# TABLES=forest: forests of the recipe (depth features, min support 100,
#   max depth 20) trained on frames 0-249 with the shared labels and with
#   the seeds+map annotation, both evaluated on 250-499 against the shared
#   labels with `semmap eval3d`.
#
#   nice -n 10 scripts/experiments/annotation.sh          # OUT=/tmp/semmap-experiments
#
# Writes OUT/annot-*.txt, OUT/annot-offset.txt, OUT/annot-forest-*.{model,eval.txt}
# and OUT/annotation.md. Delete a file to redo its step.
source "$(dirname "$0")/common.sh"
TABLES="${TABLES:-propagations offset forest}"
K="$DATA/7scenes-redkitchen"
OPS="$ROOT/docs/annotation/kitchen-ops.json"
TABLE="$OUT/annotation.md"
: >"$TABLE"

# annotate NAME PROPAGATION: OUT/annot-NAME (labels) and OUT/annot-NAME.txt.
annotate() {
  local name="$1" propagation="$2"
  if [ ! -s "$OUT/annot-$name.txt" ]; then
    echo "== annotate $name (load $(cut -d' ' -f1-3 /proc/loadavg))"
    /usr/bin/time -f "annotate $name: wall %e s, cpu %U+%S s" -a -o "$OUT/annot-$name.time" \
      "$SEMMAP" annotate --data "$K" --frames 0:499 --ops "$OPS" --propagation "$propagation" \
      --out "$OUT/annot-$name" --overwrite --eval --threads "$THREADS" --quiet \
      >"$OUT/annot-$name.txt.part" 2>&1
    mv "$OUT/annot-$name.txt.part" "$OUT/annot-$name.txt"
  fi
}

if [[ " $TABLES " == *" propagations "* || " $TABLES " == *" forest "* ]]; then
  for p in seeds map seeds+map; do annotate "$p" "$p"; done
  {
    echo "| propagation | background | table | chair | mug | floor | mean w/o bg | mean with bg | coverage |"
    echo "|---|---|---|---|---|---|---|---|---|"
    for p in seeds map seeds+map; do
      f="$OUT/annot-$p.txt"
      # "class precision recall accuracy tp fp fn": accuracy is column 4.
      acc() { awk -v c="$1" '$1 == c {print $4}' "$f"; }
      mean() { awk -v w="$1" '$1 == "mean" && $2 == w {print $6}' "$f"; }
      cov=$(awk '$1 == "coverage" {print $2}' "$f")
      echo "| $p | $(acc background) | $(acc table) | $(acc chair) | $(acc mug) | $(acc floor) | $(mean w/o) | $(mean with) | $cov |"
    done
    echo
  } >>"$TABLE"
fi

if [[ " $TABLES " == *" offset "* ]]; then
  # image:u:v:class, u and v in the depth grid.
  SEEDS="${SEEDS:-0:399:181:mug 300:532:328:mug 300:55:242:mug 0:203:253:chair 0:455:154:chair 100:547:343:chair}"
  if [ ! -s "$OUT/annot-offset.txt" ]; then
    echo "== colour offsets (load $(cut -d' ' -f1-3 /proc/loadavg))"
    : >"$OUT/annot-offset.txt.part"
    for sd in $SEEDS; do
      IFS=: read -r img u v cls <<<"$sd"
      ops="$OUT/annot-offset-$img-$u-$v.json"
      cat >"$ops" <<EOF
{"version": 1, "propagation": "seeds", "operations": [
 {"image": 0, "tool": "color_grow", "target": "foreground", "seed": [$u, $v], "low": [30, 30, 30], "high": [30, 30, 30]},
 {"image": 0, "tool": "assign_class", "class": "$cls"}]}
EOF
      for dx in 0 -5 -10 -15 -20; do
        for dy in 0 -5 -10 -15; do
          r=$("$SEMMAP" annotate --data "$K" --frames "$img" --ops "$ops" --out "$OUT/annot-offset-out" \
            --overwrite --eval --quiet --threads 1 --color-offset="$dx,$dy" 2>&1 |
            awk -v c="$cls" '$1 == c {print $2, $4}')
          echo "$sd $dx,$dy $r" >>"$OUT/annot-offset.txt.part"
        done
      done
    done
    mv "$OUT/annot-offset.txt.part" "$OUT/annot-offset.txt"
  fi
  python3 - "$OUT/annot-offset.txt" >>"$TABLE" <<'EOF'
import collections, sys
rows = [l.split() for l in open(sys.argv[1]) if len(l.split()) == 4]
by = collections.defaultdict(dict)
for seed, off, p, iou in rows:
    by[off][seed] = (float(p), float(iou))
seeds = list(dict.fromkeys(r[0] for r in rows))
print("| offset (dx, dy) | " + " | ".join("frame %s %s (%s, %s)" % (s.split(":")[0], s.split(":")[3], s.split(":")[1], s.split(":")[2]) for s in seeds) + " |")
print("|---" * (len(seeds) + 1) + "|")
for off, d in sorted(by.items(), key=lambda kv: -sum(v[1] for v in kv[1].values())):
    print("| %s | " % off + " | ".join("%.2f / %.2f" % d[s] for s in seeds) + " |")
print()
print("precision / IoU of the seed's class on the seed's own frame; rows by summed IoU.")
print()
EOF
fi

if [[ " $TABLES " == *" forest "* ]]; then
  for labels in shared annotated; do
    name="annot-forest-$labels"
    dir="$K-labels"
    [ "$labels" = annotated ] && dir="$OUT/annot-seeds+map"
    if [ ! -s "$OUT/$name.model" ]; then
      echo "== train $name (load $(cut -d' ' -f1-3 /proc/loadavg))"
      "$SEMMAP" train --data "$K" --labels "$dir" --frames 0:249 --families depth --min-support 100 \
        --max-depth 20 --threshold-pixels 2 --threads "$THREADS" --quiet --out "$OUT/$name.model" \
        >"$OUT/$name.log" 2>&1
    fi
    if [ ! -s "$OUT/$name.eval.txt" ]; then
      echo "== eval3d $name (load $(cut -d' ' -f1-3 /proc/loadavg))"
      "$SEMMAP" eval3d --model "$OUT/$name.model" --data "$K" --labels "$K-labels" --frames 250:499 \
        --threads "$THREADS" >"$OUT/$name.eval.txt.part" 2>>"$OUT/$name.log"
      mv "$OUT/$name.eval.txt.part" "$OUT/$name.eval.txt"
    fi
  done
  {
    echo "| training labels (frames 0-249) | 2D w/o bg | 3D w/o bg | 2D with bg | 3D with bg |"
    echo "|---|---|---|---|---|"
    for labels in shared annotated; do
      read -r a2 b2 a3 b3 < <(awk '/^summary/ {getline; print $3, $4, $6, $7}' "$OUT/annot-forest-$labels.eval.txt")
      echo "| $labels | $a2 | $a3 | $b2 | $b3 |"
    done
    echo
  } >>"$TABLE"
fi
cat "$TABLE"
