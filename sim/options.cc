#include "sim/options.h"

namespace agnav::sim {

Status SimOptions::Validate() const {
  RETURN_IF_ERROR(rig.Validate());
  if (max_decisions < 1 || max_decisions > 500) {
    return Status::InvalidArgument("max_decisions must be in [1, 500]");
  }
  if (max_actions < 1 || max_actions > 5000) {
    return Status::InvalidArgument("max_actions must be in [1, 5000]");
  }
  if (!(max_snap_m >= 0 && max_snap_m <= 100)) {
    return Status::InvalidArgument("max_snap_m must be in [0, 100] metres");
  }
  return Status::Ok();
}

Json SimOptions::ToJson() const {
  Json j = rig.ToJson();
  j["max_decisions"] = max_decisions;
  j["max_actions"] = max_actions;
  j["max_snap_m"] = max_snap_m;
  return j;
}

Result<SimOptions> SimOptions::FromConfig(ConfigReader* r) {
  SimOptions o;
  ASSIGN_OR_RETURN(o.rig, render::Rig::FromConfig(r));
  RETURN_IF_ERROR(r->Get("max_decisions", &o.max_decisions));
  RETURN_IF_ERROR(r->Get("max_actions", &o.max_actions));
  RETURN_IF_ERROR(r->Get("max_snap_m", &o.max_snap_m));
  RETURN_IF_ERROR(r->InContext(o.Validate()));
  return o;
}

}  // namespace agnav::sim
