#!/usr/bin/env bash
# Layout (§5.2, §8.1, §8.4): time for 12 elements, quality against exhaustive search, NLopt
# algorithms compared, stability over 300 noisy frames, element area on clutter, a document slid
# under a projected element (interference, second half), sight, the arm and hands in the user's
# view (the simulator's render from the viewer's eye).
# args: BUILD_DIR WORK_DIR DOCS_DIR; prints the Markdown section on stdout.
set -euo pipefail
build=$1
work=$2
docs=$3
out="$work/layout"
mkdir -p "$out" "$docs/img"
echo "## Layout: element placement (§5.2)"
echo
echo "\`bench/layout/layout_bench all\` (docs/LAYOUT.md explains the set-ups and the choices made on these numbers)."
echo
"$build/bench/layout/layout_bench" all "$out"
cp "$out/layout_sim.png" "$docs/img/layout_sim.png"
cp "$out/layout_flowput.png" "$docs/img/layout_clutter_flowput.png"
cp "$out/layout_static_list.png" "$docs/img/layout_clutter_static_list.png"
cp "$out/layout_slide.png" "$docs/img/layout_slide.png"
cp "$out/layout_view.png" "$docs/img/layout_view.png"
cp "$out/layout_view_east.png" "$docs/img/layout_view_east.png"
cp "$out/layout_sight.png" "$docs/img/layout_sight.png"
cp "$out/layout_sight_blind.png" "$docs/img/layout_sight_blind.png"
echo "Pictures: [\`img/layout_sim.png\`](img/layout_sim.png) (the last stability frame), [\`img/layout_clutter_flowput.png\`](img/layout_clutter_flowput.png) and [\`img/layout_clutter_static_list.png\`](img/layout_clutter_static_list.png) (a clutter variant: ours and the static list), [\`img/layout_view.png\`](img/layout_view.png) (the user's view of the sight section's first variant)."
