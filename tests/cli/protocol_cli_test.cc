// The paper's protocol: its configs select exactly the 100 R2R-CE
// val_unseen episodes of the zero-shot papers, from a dataset that holds
// all of val_unseen (`agnav run CONFIG --plan`).
#include <nlohmann/json.hpp>

#include <filesystem>
#include <set>

#include "base/file.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using testing::RunAgnav;

// val_unseen as the README's MP3D section ingests it: 1,839 episodes (the
// ids of the gt file), of which the 100 of the protocol are the real ones.
std::string FullValUnseen(const testing::TempDir& dir, std::set<int64_t>* protocol) {
  Json hundred = Json::parse(*ReadGzipFile(testing::SharedData(
      "r2r_ce/OpenNav_R2R-CE_100_bertidx.json.gz")));
  Json gt = Json::parse(*ReadGzipFile(testing::SharedData("r2r_ce/val_unseen_gt.json.gz")));
  Json episodes = Json::array();
  for (const Json& e : hundred["episodes"]) {
    protocol->insert(e["episode_id"].get<int64_t>());
    Json copy = e;
    copy.erase("instruction");
    copy["instruction"] = {{"instruction_text", e["instruction"]["instruction_text"]}};
    episodes.push_back(copy);
  }
  for (const auto& [key, g] : gt.items()) {
    const int64_t id = std::stoll(key);
    if (protocol->count(id)) continue;
    episodes.push_back({{"episode_id", id},
                        {"scene_id", "mp3d/2azQ1b91cZZ/2azQ1b91cZZ.glb"},
                        {"start_position", g["locations"].front()},
                        {"start_rotation", {0, 0, 0, 1}},
                        {"goals", {{{"position", g["locations"].back()}, {"radius", 3.0}}}},
                        {"instruction", {{"instruction_text", "walk"}}}});
  }
  const std::string path = dir / "val_unseen.json.gz";
  EXPECT_TRUE(WriteGzipFileAtomic(path, Json{{"episodes", episodes}}.dump()).ok());
  return path;
}

TEST(ProtocolCliTest, ThePapersConfigsSelectTheProtocolsHundredEpisodes) {
  testing::TempDir dir;
  std::set<int64_t> protocol;
  const std::string file = FullValUnseen(dir, &protocol);
  ASSERT_EQ(protocol.size(), 100u);
  auto ingest = RunAgnav("--json ingest episodes '" + file + "' --split val_unseen --dataset '" +
                         dir / "ds" + "'");
  ASSERT_EQ(ingest.exit_code, 0) << ingest.err;
  EXPECT_EQ(Json::parse(ingest.out)["episodes"], 1839);
  int configs = 0;
  for (const auto& f : fs::directory_iterator(testing::SourcePath("configs"))) {
    const std::string name = f.path().stem().string();
    if (name == "oracle" || name == "random") continue;  // the demo's, on its own dataset
    auto plan = RunAgnav("--json run '" + f.path().string() + "' --set dataset='" + dir / "ds" +
                         "' --set run_dir='" + dir / name + "' --plan --print-config");
    ASSERT_EQ(plan.exit_code, 0) << name << ": " << plan.err;
    const Json j = Json::parse(plan.out);
    EXPECT_EQ(j["manifest_episodes"], 100) << name;
    std::set<int64_t> selected;
    for (const Json& id : j["identity"]["episodes"]) selected.insert(id.get<int64_t>());
    EXPECT_EQ(selected, protocol) << name;
    ++configs;
  }
  EXPECT_EQ(configs, 12);
  // `episodes: all` is the whole split.
  auto all = RunAgnav("--json run '" + testing::SourcePath("configs/agenticnav.yaml") +
                      "' --set dataset='" + dir / "ds" + "' --set run_dir='" + dir / "all" +
                      "' --set episodes=all --plan");
  ASSERT_EQ(all.exit_code, 0) << all.err;
  EXPECT_EQ(Json::parse(all.out)["manifest_episodes"], 1839);
}

// Every variant config inherits from the main one and states only what
// differs (well under 25 lines of settings).
TEST(ProtocolCliTest, VariantConfigsAreShort) {
  for (const auto& f : fs::directory_iterator(testing::SourcePath("configs"))) {
    const std::string name = f.path().stem().string();
    if (name == "agenticnav" || name == "oracle" || name == "random") continue;
    const std::string text = *ReadFile(f.path().string());
    int meaningful = 0;
    size_t start = 0;
    while (start < text.size()) {
      size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      std::string line = text.substr(start, end - start);
      start = end + 1;
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      meaningful += line.find_first_not_of(" \t") != std::string::npos;
    }
    EXPECT_NE(text.find("base: agenticnav.yaml"), std::string::npos) << name;
    EXPECT_LE(meaningful, 12) << name;
  }
}

}  // namespace
}  // namespace agnav
