// RGB-D rendering with Embree: a scene built once from a pack and shared
// read-only, and a renderer that traces coherent ray packets in tiles over
// a thread pool.
//
// Pixels as habitat-sim 0.1.7's GL renderer draws them (its flat shading,
// the sensors VLN-CE uses):
// - back faces are culled (counter-clockwise front faces), as its renderer
//   enables face culling; `cull_back_faces: false` lets rays hit both sides;
// - a textured material is its texture alone (white x texture: the base
//   colour and vertex colours are not used); an untextured one is base colour
//   x vertex colour, or with `untextured: habitat` the material's ambient
//   colour, as habitat-sim shows it (black for glTF);
// - textures are sampled as the material's sampler says (wrap modes and
//   filters from the source file), trilinearly over mipmaps by default, the
//   level from the GPU's rule (GL 4.6 §8.14.1: log2 of the footprint's
//   longer axis in texels), filter weights in 1/256 steps, rounded;
// - no sRGB conversion, no multisampling.
// `headlight` adds simple cosine shading for synthetic scenes. As Habitat's
// sensors: RGB has no far limit (rays go as far as any house), and depth is
// z-depth in metres clipped to max_depth_m (a wall 28 m away reads 10 m,
// valid); 0 means the ray met no surface at all. Output is deterministic for
// a binary and CPU.
//
// Thread safety: RenderScene is immutable and shared; a Renderer owns a
// thread pool and renders one observation at a time (calls are serialised).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "base/thread_pool.h"
#include "render/camera.h"
#include "store/scene_mesh.h"

namespace agnav::render {

class RenderScene {
 public:
  // `origin` (scene id or pack path) names the scene in errors (e.g. a
  // texture that does not decode).
  static Result<std::unique_ptr<RenderScene>> Build(const SceneMesh& mesh,
                                                    const std::string& origin);
  ~RenderScene();

  struct Impl;  // opaque: Embree scene, shading records, texels (renderer.cc)
  size_t triangle_count() const;
  // Approximate resident bytes: shading records, texels and Embree's BVH (estimated).
  size_t memory_bytes() const;

 private:
  friend class Renderer;  // the only reader of the scene's insides
  const Impl& impl() const { return *impl_; }
  RenderScene() = default;
  std::unique_ptr<Impl> impl_;
};

// What an untextured material shows.
enum class UntexturedRule {
  kBase,     // its base colour x vertex colour (the source's own colours)
  kHabitat,  // its ambient colour, as habitat-sim 0.1.7's flat shader: black for glTF
};
inline constexpr EnumName<UntexturedRule> kUntexturedRules[] = {
    {UntexturedRule::kBase, "base"}, {UntexturedRule::kHabitat, "habitat"}};

// The `render:` section.
struct RenderOptions {
  // --- What changes the image: part of the run's identity (ToJson). ---
  double max_depth_m = 10.0;  // (0, 1000]: depth is clipped here (RGB is not limited)
  bool headlight = false;
  bool scalar_shading = false;  // tests: force the portable shader even where AVX2 exists
  bool cull_back_faces = true;  // habitat-sim's: rays pass through the back of a surface
  UntexturedRule untextured = UntexturedRule::kBase;

  // --- How fast: not the identity. ---
  int threads = 0;  // [0, 1024]; 0 = all cores

  Status Validate() const;  // messages name the keys below
  Json ToJson() const;      // the identity keys
  // Keys threads, max_depth_m, headlight, scalar_shading, cull_back_faces,
  // untextured; the caller finishes `reader`.
  static Result<RenderOptions> FromConfig(ConfigReader* reader);
};

struct View {
  int width = 0, height = 0;
  double yaw_offset = 0;     // radians, relative to the agent
  std::vector<uint8_t> rgb;  // 3 bytes a pixel, rows top to bottom
  std::vector<float> depth;  // metres, z-depth; 0 = invalid
  float DepthAt(int x, int y) const { return depth[size_t(y) * width + x]; }
};

struct Observation {
  std::vector<View> views;
};

// A render thread pool (`threads` 0 = one per core) with the float modes
// the shaders need set on every thread; renderers may share one.
std::unique_ptr<ThreadPool> NewRenderPool(int threads);

class Renderer {
 public:
  // Renders on `pool` when given (shared by the renderers of the episodes
  // in flight, made by NewRenderPool; it must outlive the renderer), else on
  // a pool of its own of options.threads.
  Renderer(const RenderScene& scene, const RenderOptions& options, ThreadPool* pool = nullptr);
  ~Renderer();

  // REQUIRES: rig.Validate() is OK.
  Observation Render(const Rig& rig, const Pose& pose);
  // Same, reusing `out`'s buffers: no heap allocation at all when `out` last
  // held an observation of the same rig size (the harness renders every step).
  void RenderInto(const Rig& rig, const Pose& pose, Observation* out);
  // Benchmark baseline, raw Embree: traces exactly the rays Render() would,
  // with nothing else (no shading, no output; back faces culled only when
  // asked, to measure what culling costs). Returns the number of hits.
  int64_t TraceOnly(const Rig& rig, const Pose& pose, bool cull_back_faces = false);
  int threads() const { return pool_->threads(); }
  double max_depth_m() const { return options_.max_depth_m; }
  // The render threads, for work between renders (the harness encodes the
  // views on them). Not during a Render call.
  ThreadPool* pool() { return pool_; }
  // True when shading runs on the AVX2 path (CPU support; no vertex colours
  // drawn; every texture sampled trilinearly with repeat or clamp wrapping).
  bool UsesVectorShading() const;
  // True when untextured surfaces multiply the mesh's vertex colours
  // (untextured: base, and the mesh has them).
  bool DrawsVertexColors() const;

 private:
  const RenderScene& scene_;
  RenderOptions options_;
  std::unique_ptr<ThreadPool> own_pool_;
  ThreadPool* pool_;
  struct Strips;  // per-worker shading buffers (renderer.cc)
  std::unique_ptr<Strips> strips_;
};

}  // namespace agnav::render
