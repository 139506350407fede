#include "ingest/ingest_bench.h"

#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <algorithm>

#include "base/clock.h"
#include "base/log.h"
#include "ingest/ingest.h"
#include "store/pack.h"

namespace agnav::ingest {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

Result<Json> BenchIngest(const BenchIngestOptions& options) {
  if (options.repeats < 1) return Status::InvalidArgument("--repeats must be at least 1");
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(options.work_dir, /*create=*/true));
  Json scenes = Json::array();
  for (size_t i = 0; i < options.inputs.size(); ++i) {
    const BenchIngestInput& in = options.inputs[i];
    SceneIngestRequest req;
    req.files = {in.path};
    req.scene_id = "bench_" + std::to_string(i);
    req.import.up = in.up;
    req.force = true;
    std::vector<double> ingest_s, pack_s, assimp_s;
    SceneIngestResult last;
    for (int r = 0; r < options.repeats; ++r) {
      Stopwatch t;
      ASSIGN_OR_RETURN(last, IngestScene(dataset.get(), req));
      ingest_s.push_back(t.Seconds());
    }
    size_t triangles = 0;
    for (int r = 0; r < options.repeats; ++r) {
      Stopwatch t;
      ASSIGN_OR_RETURN(store::ScenePack pack, store::ReadPack(last.pack_path));
      pack_s.push_back(t.Seconds());
      triangles = pack.mesh.triangle_count();
    }
    for (int r = 0; r < options.repeats; ++r) {
      Stopwatch t;
      Assimp::Importer importer;
      importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, 0);
      const aiScene* scene = importer.ReadFile(in.path, AssimpImportFlags());
      assimp_s.push_back(t.Seconds());
      if (scene == nullptr) return Status::InvalidArgument(in.path + ": Assimp cannot import it");
    }
    double pack_load = Median(pack_s), assimp = Median(assimp_s);
    Json j = {{"label", in.label.empty() ? in.path : in.label},
              {"path", in.path},
              {"triangles", triangles},
              {"textures", last.textures},
              {"source_bytes", last.source_bytes},
              {"pack_bytes", last.pack_bytes},
              {"pack_to_source_size", double(last.pack_bytes) / std::max<uint64_t>(1, last.source_bytes)},
              {"ingest_s", Median(ingest_s)},
              {"pack_load_s", pack_load},
              {"assimp_import_s", assimp},
              {"load_speedup", assimp / std::max(pack_load, 1e-9)}};
    log::Info("{}: {} tris, source {} B, pack {} B, ingest {:.3f} s, load {:.4f} s vs assimp {:.4f} s "
              "({:.1f}x)", j["label"].get<std::string>(), triangles, last.source_bytes,
              last.pack_bytes, Median(ingest_s), pack_load, assimp, assimp / std::max(pack_load, 1e-9));
    scenes.push_back(j);
  }
  return Json{{"benchmark", "ingest"}, {"repeats", options.repeats}, {"scenes", scenes}};
}

}  // namespace agnav::ingest
