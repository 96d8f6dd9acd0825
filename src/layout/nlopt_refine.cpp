#include "layout/nlopt_refine.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cmath>

#include "core/angles.hpp"

namespace flowput::layout::detail {

namespace {

// Variable scales: one unit of the optimiser's variables is 1 cm, 0.05 of scale, 5° (so that
// the initial steps and tolerances are alike in every dimension, which PRAXIS needs).
constexpr double kUnitXY = 0.01, kUnitS = 0.05, kUnitA = 5.0 * kPiD / 180.0;

// Optimiser variables ↔ pose.
ElementPose to_pose(const Problem& p, const double* z) {
  const Element& e = *p.e;
  ElementPose v;
  v.x = static_cast<float>(p.x0 + z[0] * kUnitXY);
  v.y = static_cast<float>(p.y0 + z[1] * kUnitXY);
  int k = 2;
  auto map_bounded = [&](double zk, double lo, double hi, double unit) {
    if (!p.reparam) return zk * unit;
    const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    if (half <= 0) return mid;
    return mid + half * std::sin(zk * unit / half);
  };
  v.s = p.fixed_s ? p.s_fixed : static_cast<float>(map_bounded(z[k++], e.s_min, e.s_max, kUnitS));
  v.alpha = static_cast<float>(map_bounded(z[k], e.alpha_min, e.alpha_max, kUnitA));
  return v;
}

void from_pose(const Problem& p, const ElementPose& v, double* z) {
  const Element& e = *p.e;
  z[0] = (v.x - p.x0) / kUnitXY;
  z[1] = (v.y - p.y0) / kUnitXY;
  int k = 2;
  auto unmap = [&](double x, double lo, double hi, double unit) {
    if (!p.reparam) return x / unit;
    const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    if (half <= 0) return 0.0;
    return std::asin(std::clamp((x - mid) / half, -1.0, 1.0)) * half / unit;
  };
  if (!p.fixed_s) z[k++] = unmap(v.s, e.s_min, e.s_max, kUnitS);
  z[k] = unmap(v.alpha, e.alpha_min, e.alpha_max, kUnitA);
}

struct NloptContext {
  const Problem* p;
  nlopt_opt opt;
  ElementPose best;
  Scored best_score;
};

double nlopt_objective(unsigned n, const double* z, double* grad, void* data) {
  (void)n;
  (void)grad;  // derivative-free algorithms only
  auto* ctx = static_cast<NloptContext*>(data);
  const Problem& p = *ctx->p;
  if (Clock::now() >= p.deadline) {
    *p.out_of_time = true;
    nlopt_force_stop(ctx->opt);
  }
  ++*p.evals;
  const ElementPose v = to_pose(p, z);
  const Scored s = evaluate(p, v);
  if (s.f < ctx->best_score.f) {
    ctx->best_score = s;
    ctx->best = v;
  }
  return s.f;
}

nlopt_algorithm nlopt_id(Algorithm a) {
  switch (a) {
    case Algorithm::praxis:
    case Algorithm::praxis_reparam: return NLOPT_LN_PRAXIS;
    case Algorithm::bobyqa: return NLOPT_LN_BOBYQA;
    case Algorithm::cobyla: return NLOPT_LN_COBYLA;
    case Algorithm::neldermead: return NLOPT_LN_NELDERMEAD;
    case Algorithm::sbplx: return NLOPT_LN_SBPLX;
  }
  return NLOPT_LN_BOBYQA;
}

}  // namespace

// Local refinement from `start`; returns the best pose seen (never worse than the start).
std::pair<ElementPose, Scored> refine(Problem p, const ElementPose& start, Algorithm algorithm, int max_evals) {
  const Element& e = *p.e;
  p.reparam = algorithm == Algorithm::praxis_reparam;
  p.x0 = start.x;
  p.y0 = start.y;
  const unsigned n = p.fixed_s ? 3 : 4;
  double z[4], lb[4], ub[4], step[4], xtol[4];
  ElementPose s0 = start;
  s0.s = std::clamp(s0.s, e.s_min, e.s_max);
  s0.alpha = std::clamp(s0.alpha, e.alpha_min, e.alpha_max);
  from_pose(p, s0, z);
  const surface::TableGrid& g = p.map->grid();
  lb[0] = (g.x_min - p.x0) / kUnitXY;
  ub[0] = (g.x_max() - p.x0) / kUnitXY;
  lb[1] = (g.y_min - p.y0) / kUnitXY;
  ub[1] = (g.y_max() - p.y0) / kUnitXY;
  step[0] = step[1] = 1.0;  // 1 cm
  xtol[0] = xtol[1] = 0.02;  // 0.2 mm
  int k = 2;
  if (!p.fixed_s) {
    lb[k] = e.s_min / kUnitS;
    ub[k] = e.s_max / kUnitS;
    step[k] = 1.0;
    xtol[k] = 0.02;
    ++k;
  }
  lb[k] = e.alpha_min / kUnitA;
  ub[k] = e.alpha_max / kUnitA;
  step[k] = 1.0;
  xtol[k] = 0.02;
  // Degenerate bounds (s_min = s_max, α_min = α_max): give the bounded algorithms a sliver.
  for (unsigned i = 0; i < n; ++i) {
    if (ub[i] - lb[i] < 1e-6) {
      lb[i] -= 1e-6;
      ub[i] += 1e-6;
      step[i] = 1e-7;
    } else {
      step[i] = std::min(step[i], 0.25 * (ub[i] - lb[i]));
    }
  }
  nlopt_opt opt = nlopt_create(nlopt_id(algorithm), n);
  NloptContext ctx{&p, opt, s0, evaluate(p, s0)};
  ++*p.evals;
  nlopt_set_min_objective(opt, nlopt_objective, &ctx);
  if (!p.reparam) {
    nlopt_set_lower_bounds(opt, lb);
    nlopt_set_upper_bounds(opt, ub);
  }
  nlopt_set_initial_step(opt, step);
  nlopt_set_xtol_abs(opt, xtol);
  nlopt_set_ftol_abs(opt, 1e-5);
  nlopt_set_maxeval(opt, max_evals);
  double fmin = 0;
  nlopt_optimize(opt, z, &fmin);  // the result code does not matter: ctx keeps the best pose seen
  nlopt_destroy(opt);
  ElementPose best = ctx.best;
  best.s = std::clamp(best.s, e.s_min, e.s_max);
  best.alpha = std::clamp(best.alpha, e.alpha_min, e.alpha_max);
  if (p.fixed_s) best.s = p.s_fixed;
  return {best, evaluate(p, best)};
}

}  // namespace flowput::layout::detail
