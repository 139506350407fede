#include "bench/ingest_bench.h"

#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include <algorithm>

#include "base/clock.h"
#include "base/log.h"
#include "ingest/ingest.h"
#include "store/pack.h"

namespace agnav::bench {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Runs `fn` at least `repeats` times and until `min_total_s` has passed, so
// sub-millisecond loads are timed over many runs; returns the median.
template <typename Fn>
Result<double> TimeMedian(int repeats, double min_total_s, Fn fn) {
  std::vector<double> times;
  Stopwatch total;
  while (static_cast<int>(times.size()) < repeats ||
         (total.Seconds() < min_total_s && times.size() < 10000)) {
    Stopwatch t;
    RETURN_IF_ERROR(fn());
    times.push_back(t.Seconds());
  }
  return Median(times);
}

}  // namespace

Result<Json> BenchIngest(const BenchIngestOptions& options) {
  if (options.repeats < 1) return Status::InvalidArgument("--repeats must be at least 1");
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(options.work_dir, /*create=*/true));
  Json scenes = Json::array();
  for (size_t i = 0; i < options.inputs.size(); ++i) {
    const BenchIngestInput& in = options.inputs[i];
    ingest::SceneIngestRequest req;
    req.files = {in.path};
    req.scene_id = "bench_" + std::to_string(i);
    req.import.up = in.up;
    req.force = true;
    ingest::SceneIngestResult last;
    ASSIGN_OR_RETURN(double ingest_s, TimeMedian(options.repeats, 0.0, [&]() -> Status {
                       ASSIGN_OR_RETURN(last, ingest::IngestScene(dataset.get(), req));
                       return Status::Ok();
                     }));
    size_t triangles = 0;
    ASSIGN_OR_RETURN(double pack_load,
                     TimeMedian(options.repeats, options.min_seconds, [&]() -> Status {
                       // The mesh and its appearance: what Assimp delivers (the navmesh is extra).
                       ASSIGN_OR_RETURN(store::ScenePack pack,
                                        store::ReadPack(last.pack_path, {.extra_sections = false}));
                       triangles = pack.mesh.triangle_count();
                       return Status::Ok();
                     }));
    ASSIGN_OR_RETURN(double assimp,
                     TimeMedian(options.repeats, options.min_seconds, [&]() -> Status {
                       Assimp::Importer importer;
                       importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, 0);
                       if (importer.ReadFile(in.path, ingest::AssimpImportFlags()) == nullptr) {
                         return Status::InvalidArgument(in.path + ": Assimp cannot import it");
                       }
                       return Status::Ok();
                     }));
    Json j = {
        {"label", in.label.empty() ? in.path : in.label},
        {"path", in.path},
        {"triangles", triangles},
        {"textures", last.textures},
        {"source_bytes", last.source_bytes},
        {"pack_bytes", last.pack_bytes},
        {"pack_to_source_size", double(last.pack_bytes) / std::max<uint64_t>(1, last.source_bytes)},
        {"ingest_s", ingest_s},
        {"pack_load_s", pack_load},
        {"assimp_import_s", assimp},
        {"load_speedup", assimp / std::max(pack_load, 1e-9)}};
    log::Info(
        "{}: {} tris, source {} B, pack {} B, ingest {:.3f} s, load {:.4f} s vs assimp {:.4f} s "
        "({:.1f}x)",
        j["label"].get<std::string>(), triangles, last.source_bytes, last.pack_bytes, ingest_s,
        pack_load, assimp, assimp / std::max(pack_load, 1e-9));
    scenes.push_back(j);
  }
  return Json{{"benchmark", "ingest"}, {"repeats", options.repeats}, {"scenes", scenes}};
}

}  // namespace agnav::bench
