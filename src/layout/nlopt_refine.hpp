#pragma once
// The NLopt adapter of the layout optimiser (internal to the layout module): one element's pose
// v = (x, y, s, α) refined locally by one of NLopt's derivative-free algorithms, on scaled
// variables (1 unit = 1 cm, 0.05 of scale, 5°) with s and α held in their bounds.
#include <utility>

#include "layout/layout.hpp"
#include "layout/objective.hpp"

namespace flowput::layout::detail {

// Local refinement of p's element from `start` with `algorithm`, at most `max_evals` evaluations
// (stops early at p.deadline, setting *p.out_of_time; counts into *p.evals). Returns the best pose
// seen, never worse than the start, with its score. Not reentrant with another stochastic NLopt
// run: NLopt's random steps draw from one process-wide generator (layout.hpp).
std::pair<ElementPose, Scored> refine(Problem p, const ElementPose& start, Algorithm algorithm, int max_evals);

}  // namespace flowput::layout::detail
