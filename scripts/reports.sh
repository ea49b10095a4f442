#!/usr/bin/env bash
# Regenerates every report under docs/results/ from the full BorealTC set
# (not run by CI: together they take about an hour on the 2-core machine).
# Each report also names the one command that made it; this runs them all.
#   scripts/reports.sh [BOREALTC_DIR] [REPORT ...]
# REPORT is any of: classifiers filter clustering ceiling selection k k-six (default: all).
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:-../shared/data/borealtc}"
shift || true
reports=("$@")
[ ${#reports[@]} -eq 0 ] && reports=(classifiers filter clustering ceiling selection k k-six)
[ -d "$data" ] || { echo "reports.sh: $data: no BorealTC folder there" >&2; exit 2; }

lab=(cargo run --release -p terrain-lab --)
for r in "${reports[@]}"; do
    echo "== $r"
    case "$r" in
    # The scikit-learn line (--sklearn) needs python3 with scikit-learn
    # (scripts/requirements-test.txt); without it the report says it is absent.
    classifiers) "${lab[@]}" classifiers --input "$data" --classifier all --sklearn --partial \
        --force --report docs/results/classifiers.md ;;
    filter) "${lab[@]}" filter --input "$data" --classifier gmm,mlp,forest,svm --paths natural,mixed,artificial --sklearn \
        --channels all --features lb --reruns 50 --force --report docs/results/filter.md ;;
    clustering) "${lab[@]}" clustering --input "$data" --reruns 50 --force --report docs/results/clustering.md ;;
    ceiling)
        # The ceiling prints Markdown tables; clustering-ceiling.md holds them
        # with their discussion, so its numbers are checked, not overwritten.
        for ch in az all; do
            "${lab[@]}" ceiling --input "$data" --channels "$ch" --reruns 50 --patch-len 16
        done ;;
    selection) "${lab[@]}" selection --input "$data" --reruns 12 --wrapper-reruns 3 \
        --force --report docs/results/selection.md ;;
    k) "${lab[@]}" k --input "$data" --reruns 50 --force --report docs/results/k.md ;;
    k-six) "${lab[@]}" k --input "$data" --channels all \
        --k-methods bic,xmeans,gmeans,pgmeans --reruns 50 --force --report docs/results/k-six-channels.md ;;
    *) echo "reports.sh: unknown report $r (classifiers filter clustering ceiling selection k k-six)" >&2; exit 2 ;;
    esac
done
