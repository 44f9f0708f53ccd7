// rgbd_log ate <estimate> <reference> [--max-gap s] [--rpe-delta N] [--json F]: the accuracy of
// one TUM-format trajectory against another (ATE after rigid alignment, RPE), the samples paired
// by timestamp — to score a `fuse --trajectory` output against any reference, not only the
// source's own poses (docs/reconstruction.md: 7-Scenes against its second pseudo ground truth).
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "remote_server/reconstruction/trajectory_metrics.h"
#include "remote_server/sources/dataset_io.h"
#include "remote_server/tools/rgbd_log/commands.h"

namespace fr::rgbd_log {
namespace {

struct AteArgs {
  std::string estimate, reference, json_out;
  double max_gap_s = 0.02;
  int rpe_delta = 1;
};

int RunAte(const AteArgs& a) {
  auto estimate = dataset_io::LoadTumTrajectory(a.estimate);
  if (!estimate.ok()) return Fail(estimate.status());
  auto reference = dataset_io::LoadTumTrajectory(a.reference);
  if (!reference.ok()) return Fail(reference.status());
  const recon::AssociatedTrajectories pairs =
      recon::AssociateByTime(*estimate, *reference, a.max_gap_s);
  auto e = recon::CompareTrajectories(pairs.estimate, pairs.reference, a.rpe_delta);
  if (!e.ok()) {
    return Fail(e.status().WithContext(
        a.estimate + " vs " + a.reference + ": " + std::to_string(pairs.estimate.size()) +
        " poses paired within " + std::to_string(a.max_gap_s) + " s"));
  }
  std::printf("%zu of %zu estimated poses paired with %zu reference poses (max gap %.3f s)\n",
              pairs.estimate.size(), estimate->size(), reference->size(), a.max_gap_s);
  std::printf(
      "ATE RMSE %.2f cm (mean %.2f, median %.2f, max %.2f), RPE %.2f cm / %.3f deg per %d\n",
      100 * e->ate_rmse_m, 100 * e->ate_mean_m, 100 * e->ate_median_m, 100 * e->ate_max_m,
      100 * e->rpe_translation_rmse_m, e->rpe_rotation_rmse_deg, a.rpe_delta);
  if (!a.json_out.empty()) {
    const nlohmann::json j = {{"estimate", a.estimate},
                              {"reference", a.reference},
                              {"paired", pairs.estimate.size()},
                              {"estimated_poses", estimate->size()},
                              {"reference_poses", reference->size()},
                              {"ate_rmse_m", e->ate_rmse_m},
                              {"ate_mean_m", e->ate_mean_m},
                              {"ate_median_m", e->ate_median_m},
                              {"ate_max_m", e->ate_max_m},
                              {"rpe_delta", a.rpe_delta},
                              {"rpe_translation_rmse_m", e->rpe_translation_rmse_m},
                              {"rpe_rotation_rmse_deg", e->rpe_rotation_rmse_deg}};
    std::ofstream out(a.json_out);
    out << j.dump(2) << "\n";
    if (!out) return Fail(IoError(a.json_out + ": cannot write"));
  }
  return 0;
}

}  // namespace

Subcommand AddAteCommand(CLI::App* app) {
  auto a = std::make_shared<AteArgs>();
  auto* ate = app->add_subcommand(
      "ate", "compare two TUM-format trajectories: ATE (rigid alignment) and RPE");
  ate->add_option("estimate", a->estimate, "estimated trajectory (t tx ty tz qx qy qz qw)")
      ->required();
  ate->add_option("reference", a->reference, "reference trajectory, same format")->required();
  ate->add_option("--max-gap", a->max_gap_s, "max timestamp gap in s for a pair (default 0.02)")
      ->check(CLI::PositiveNumber);
  ate->add_option("--rpe-delta", a->rpe_delta, "RPE over this many paired poses (default 1)")
      ->check(CLI::PositiveNumber);
  ate->add_option("--json", a->json_out, "write the figures as JSON");
  return {ate, [a] { return RunAte(*a); }};
}

}  // namespace fr::rgbd_log
