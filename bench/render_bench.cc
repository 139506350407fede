#include "bench/render_bench.h"

#include <algorithm>

#include "base/clock.h"

namespace agnav::bench {
namespace {

struct Timing {
  double rays_per_s = 0;
  double median_ms = 0;
};

// Times `a` and `b` in alternation (a, b, a, b, ...) until each has run for
// `min_seconds`: on a shared, noisy machine both see the same load, so their
// ratio is fair even when absolute rates drift.
template <typename A, typename B>
std::pair<Timing, Timing> MeasureInterleaved(double min_seconds, int64_t rays_per_call, A a, B b) {
  a();  // warm-up: page in the BVH and textures
  b();
  std::vector<double> ta, tb;
  double sa = 0, sb = 0;
  while (ta.size() < 3 || sa < min_seconds || sb < min_seconds) {
    Stopwatch t1;
    a();
    ta.push_back(t1.Seconds());
    sa += ta.back();
    Stopwatch t2;
    b();
    tb.push_back(t2.Seconds());
    sb += tb.back();
  }
  auto finish = [&](std::vector<double>& t, double sum) {
    std::sort(t.begin(), t.end());
    return Timing{rays_per_call * t.size() / sum, t[t.size() / 2] * 1e3};
  };
  return {finish(ta, sa), finish(tb, sb)};
}

}  // namespace

Result<Json> BenchRender(const render::RenderScene& scene, const RenderBenchOptions& o) {
  if (o.poses.empty()) return Status::InvalidArgument("bench render: no poses");
  const int64_t rays = int64_t(o.rig.views) * o.rig.camera.width * o.rig.camera.height;
  Json rps = Json::object(), out = Json::object();
  int64_t hits = 0, traced = 0;
  for (int t : o.threads) {
    render::RenderOptions ro;
    ro.threads = t;
    ro.headlight = o.headlight;
    render::Renderer r(scene, ro);
    size_t i = 0, j = 0;
    render::Observation obs;  // reused, as an episode loop would
    auto [full, raw] = MeasureInterleaved(
        o.min_seconds, rays, [&] { r.RenderInto(o.rig, o.poses[i++ % o.poses.size()], &obs); },
        [&] {
          hits += r.TraceOnly(o.rig, o.poses[j++ % o.poses.size()]);
          traced += rays;
        });
    // What back-face culling alone costs: the same rays with the filter on.
    auto [culled, raw2] = MeasureInterleaved(
        o.min_seconds, rays,
        [&] { hits += r.TraceOnly(o.rig, o.poses[i++ % o.poses.size()], true); },
        [&] { hits += r.TraceOnly(o.rig, o.poses[j++ % o.poses.size()]); });
    std::string k = std::to_string(t) + "t";
    rps["rgbd_" + k] = full.rays_per_s;
    rps["raw_" + k] = raw.rays_per_s;
    rps["raw_culled_" + k] = culled.rays_per_s;
    out["rgbd_over_raw_" + k] = full.rays_per_s / raw.rays_per_s;
    out["culled_over_raw_" + k] = culled.rays_per_s / raw2.rays_per_s;
    out["observation_ms_" + k] = full.median_ms;
    out["raw_observation_ms_" + k] = raw.median_ms;
  }
  out["rays_per_s"] = rps;
  out["rays_per_observation"] = rays;
  out["views"] = o.rig.views;
  out["width"] = o.rig.camera.width;
  out["height"] = o.rig.camera.height;
  out["poses"] = o.poses.size();
  out["hit_fraction"] = traced ? double(hits) / traced : 0.0;
  out["triangles"] = scene.triangle_count();
  return out;
}

}  // namespace agnav::bench
