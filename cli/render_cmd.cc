// agnav render
#include <cmath>
#include <cstdio>

#include "cli/command.h"
#include "cli/parse.h"
#include "render/image_io.h"
#include "render/renderer.h"
#include "sim/scene_session.h"

namespace agnav::cli {
namespace {

struct RenderFlags {
  std::string dataset, scene, pose, out;
  render::Rig rig;
  render::RenderOptions options;
  double max_snap_m = 0.5;
  bool no_snap = false;
};

Result<Outcome> RunRender(const RenderFlags& f) {
  ASSIGN_OR_RETURN(std::vector<double> p, ParseNumbers(f.pose, 4, "--pose"));
  RETURN_IF_ERROR(f.rig.Validate());
  RETURN_IF_ERROR(f.options.Validate());
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(f.dataset, /*create=*/false));
  sim::SceneSessionOptions so;
  so.navmesh = !f.no_snap;
  so.navmesh_required = false;
  ASSIGN_OR_RETURN(auto session, sim::SceneSession::Open(dataset.get(), f.scene, so));
  Pose pose{{p[0], p[1], p[2]}, p[3] * M_PI / 180};
  Json snap_info = nullptr;
  if (!f.no_snap && session->has_navmesh()) {
    ASSIGN_OR_RETURN(auto query, session->NewQuery());
    ASSIGN_OR_RETURN(sim::SnappedPose snapped, session->Snap(*query, pose, f.max_snap_m));
    if (snapped.snapped_m > 1e-3) {
      std::fprintf(stderr, "pose snapped %.3f m onto the navmesh: (%.4f, %.4f, %.4f)\n",
                   snapped.snapped_m, snapped.pose.position[0], snapped.pose.position[1],
                   snapped.pose.position[2]);
    }
    snap_info = {{"snapped_m", snapped.snapped_m}};
    pose = snapped.pose;
  } else if (!f.no_snap) {
    std::fprintf(stderr, "scene %s has no navmesh: rendering the pose as given\n", f.scene.c_str());
  }
  render::Renderer renderer(session->render_scene(), f.options);
  render::Observation obs = renderer.Render(f.rig, pose);
  ASSIGN_OR_RETURN(auto files, render::WriteObservation(obs, f.out, f.options.max_depth_m));
  Json views = Json::array();
  for (size_t k = 0; k < files.size(); ++k) {
    int valid = 0;
    for (float d : obs.views[k].depth) valid += d > 0;
    views.push_back({{"view", k},
                     {"yaw_offset_deg", obs.views[k].yaw_offset * 180 / M_PI},
                     {"rgb", files[k].rgb},
                     {"depth", files[k].depth},
                     {"depth_preview", files[k].preview},
                     {"valid_depth_fraction", double(valid) / obs.views[k].depth.size()}});
    std::fprintf(stderr, "view %zu (%+.0f deg): %s, %s\n", k, obs.views[k].yaw_offset * 180 / M_PI,
                 files[k].rgb.c_str(), files[k].depth.c_str());
  }
  return Outcome{Json{
      {"scene", f.scene},
      {"pose_used", {pose.position[0], pose.position[1], pose.position[2], pose.yaw * 180 / M_PI}},
      {"snap", snap_info},
      {"views", views},
      {"out", f.out}}};
}

}  // namespace

void AddRenderCommand(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  auto f = std::make_shared<RenderFlags>();
  CLI::App* c = app->add_subcommand("render", "render the RGB-D views of a pose");
  c->add_option("--dataset", f->dataset, "dataset directory")->required();
  c->add_option("--scene", f->scene, "scene id")->required();
  c->add_option("--pose", f->pose, "agent base x,y,z (metres) and yaw (degrees, left positive)")
      ->required();
  c->add_option("--out", f->out, "output directory")->required();
  AddRigSizeFlags(c, &f->rig);
  c->add_option("--hfov", f->rig.camera.hfov_deg, "horizontal field of view, degrees")
      ->capture_default_str();
  c->add_option("--camera-height", f->rig.camera_height_m, "metres above the agent base")
      ->capture_default_str();
  c->add_option("--max-depth", f->options.max_depth_m,
                "metres: depth reads at most this (as Habitat's sensor clips)")
      ->capture_default_str();
  c->add_option("--threads", f->options.threads, "render threads (0 = all cores)")
      ->capture_default_str();
  c->add_flag("--headlight", f->options.headlight, "simple headlight shading (synthetic scenes)");
  c->add_option("--max-snap", f->max_snap_m, "refuse poses farther than this from the navmesh (m)")
      ->capture_default_str();
  c->add_flag("--no-snap", f->no_snap, "render the pose exactly as given");
  Bind(c, flags, exit_code, [f]() { return RunRender(*f); });
}

}  // namespace agnav::cli
