// Validate / ToJson / FromConfig of the rig and the render options.
#include <cmath>

#include "render/camera.h"
#include "render/renderer.h"

namespace agnav::render {

Status Rig::Validate() const {
  if (views < 1 || views > kMaxViews) {
    return Status::InvalidArgument("views must be in [1, " + std::to_string(kMaxViews) + "], not " +
                                   std::to_string(views));
  }
  if (camera.width < 1 || camera.width > 8192 || camera.height < 1 || camera.height > 8192) {
    return Status::InvalidArgument("width and height must be in [1, 8192], not " +
                                   std::to_string(camera.width) + " x " +
                                   std::to_string(camera.height));
  }
  // What one observation holds (RGB, depth, the harness's buffers: about
  // 16 bytes a pixel) must fit memory: bounded as a product, not per factor.
  const int64_t pixels = int64_t(views) * camera.width * camera.height;
  if (pixels > kMaxRigPixels) {
    return Status::InvalidArgument("views x width x height is " + std::to_string(views) + " x " +
                                   std::to_string(camera.width) + " x " +
                                   std::to_string(camera.height) + " = " +
                                   std::to_string(pixels / 1000000) + " Mpixel; at most " +
                                   std::to_string(kMaxRigPixels / 1000000) +
                                   " Mpixel (about 1 GB of buffers) fit an "
                                   "observation");
  }
  if (!(camera.hfov_deg > 0 && camera.hfov_deg < 180)) {
    return Status::InvalidArgument("hfov_deg must be in (0, 180) degrees");
  }
  if (!(camera_height_m >= 0 && camera_height_m <= 10)) {
    return Status::InvalidArgument("camera_height_m must be in [0, 10] metres");
  }
  return Status::Ok();
}

Json Rig::ToJson() const {
  return Json{{"views", views},
              {"width", camera.width},
              {"height", camera.height},
              {"hfov_deg", camera.hfov_deg},
              {"camera_height_m", camera_height_m}};
}

Result<Rig> Rig::FromConfig(ConfigReader* r) {
  Rig rig;
  RETURN_IF_ERROR(r->Get("views", &rig.views));
  RETURN_IF_ERROR(r->Get("width", &rig.camera.width));
  RETURN_IF_ERROR(r->Get("height", &rig.camera.height));
  RETURN_IF_ERROR(r->Get("hfov_deg", &rig.camera.hfov_deg));
  RETURN_IF_ERROR(r->Get("camera_height_m", &rig.camera_height_m));
  RETURN_IF_ERROR(r->InContext(rig.Validate()));
  return rig;
}

Status RenderOptions::Validate() const {
  if (threads < 0 || threads > 1024) return Status::InvalidArgument("threads must be in [0, 1024]");
  if (!(max_depth_m > 0 && max_depth_m <= 1000)) {
    return Status::InvalidArgument("max_depth_m must be in (0, 1000] metres");
  }
  return Status::Ok();
}

Json RenderOptions::ToJson() const {
  return Json{{"max_depth_m", max_depth_m},
              {"headlight", headlight},
              {"scalar_shading", scalar_shading},
              {"cull_back_faces", cull_back_faces},
              {"untextured", NameOf<UntexturedRule>(kUntexturedRules, untextured)}};
}

Result<RenderOptions> RenderOptions::FromConfig(ConfigReader* r) {
  RenderOptions o;
  RETURN_IF_ERROR(r->Get("threads", &o.threads));
  RETURN_IF_ERROR(r->Get("max_depth_m", &o.max_depth_m));
  RETURN_IF_ERROR(r->Get("headlight", &o.headlight));
  RETURN_IF_ERROR(r->Get("scalar_shading", &o.scalar_shading));
  RETURN_IF_ERROR(r->Get("cull_back_faces", &o.cull_back_faces));
  RETURN_IF_ERROR(r->GetEnum<UntexturedRule>("untextured", kUntexturedRules, &o.untextured));
  RETURN_IF_ERROR(r->InContext(o.Validate()));
  return o;
}

}  // namespace agnav::render
