#include "cobsp_sim/monte_carlo.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace cobsp::sim {

namespace {

// Standard normal quantile (Acklam's rational approximation, |error| < 1.2e-9).
double normal_quantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double lo = 0.02425;
  if (p < lo) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - lo) return -normal_quantile(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

}  // namespace

double chi_square_quantile(double p, double k) {
  const double z = normal_quantile(p);
  const double h = 2.0 / (9.0 * k);
  const double x = 1.0 - h + z * std::sqrt(h);
  return k * x * x * x;
}

Result<MonteCarloResult> run_monte_carlo(const Scenario& scenario, const World& world, int runs,
                                         const Progress& progress) {
  if (runs < 1) return invalid_argument("Monte Carlo needs at least one run");
  const auto start = std::chrono::steady_clock::now();
  MonteCarloResult mc;
  for (int i = 0; i < runs; ++i) {
    auto run = run_passive(scenario, world, run_seed(scenario, i), [&](int done, int total) {
      if (progress) progress(i * total + done, runs * total);
    });
    if (!run) return run.status().with_context("run " + std::to_string(i));
    mc.runs.push_back(std::move(*run));
  }
  MonteCarloResult out = summarize_runs(std::move(mc.runs));
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

MonteCarloResult summarize_runs(std::vector<RunResult> runs_in) {
  MonteCarloResult mc;
  mc.runs = std::move(runs_in);
  const int runs = static_cast<int>(mc.runs.size());
  // Closed-loop runs end when their mission does: statistics over the
  // keyframes every run has.
  std::size_t per_run = mc.runs.front().records.size();
  for (const RunResult& r : mc.runs) per_run = std::min(per_run, r.records.size());
  for (std::size_t n = 0; n < per_run; ++n) {
    KeyframeStats s;
    const KeyframeRecord& first = mc.runs.front().records[n];
    s.robot = first.robot;
    s.keyframe = first.keyframe;
    s.t = first.t;
    for (const RunResult& r : mc.runs) {
      const KeyframeRecord& rec = r.records[n];
      s.rms_position_error += (rec.p_est - rec.p_true).squaredNorm();
      s.mean_position_sigma += std::sqrt(rec.P_position.trace() / 3);
      s.mean_nees_position += rec.nees_position;
      s.rms_bias_error += (rec.bias_est - rec.bias_true).squaredNorm();
      s.mean_bias_sigma += std::sqrt(rec.P_bias.trace() / 3);
      s.mean_nees_bias += rec.nees_bias;
      s.rms_drift_error += (rec.drift_est - rec.drift_true).squaredNorm();
      s.mean_drift_sigma += std::sqrt(rec.P_drift.trace() / 3);
      s.mean_nees_drift += rec.nees_drift;
      s.mean_cross_position += rec.cross_position;
    }
    const double n_runs = static_cast<double>(runs);
    // RMS per axis, so that it compares with the per-axis sigma.
    s.rms_position_error = std::sqrt(s.rms_position_error / (3 * n_runs));
    s.rms_bias_error = std::sqrt(s.rms_bias_error / (3 * n_runs));
    s.rms_drift_error = std::sqrt(s.rms_drift_error / (3 * n_runs));
    s.mean_position_sigma /= n_runs;
    s.mean_nees_position /= n_runs;
    s.mean_bias_sigma /= n_runs;
    s.mean_nees_bias /= n_runs;
    s.mean_drift_sigma /= n_runs;
    s.mean_nees_drift /= n_runs;
    s.mean_cross_position /= n_runs;
    mc.stats.push_back(s);
  }
  const double dof = 3.0 * runs;
  mc.nees_band_low = chi_square_quantile(0.025, dof) / runs;
  mc.nees_band_high = chi_square_quantile(0.975, dof) / runs;
  return mc;
}

}  // namespace cobsp::sim
