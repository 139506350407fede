// The HTML report (review/) redraws each decision step's views at the stored pose; a
// run whose model chose among numbered candidates gets the candidates drawn
// again, so the pages show exactly the images the model was sent: every
// redrawn JPEG has the SHA-256 the response cache recorded for the request.
#include <filesystem>
#include <map>

#include "base/file.h"
#include "base/sha256.h"
#include "review/html_report.h"
#include "store/response_cache.h"
#include "store/run_store.h"
#include "tests/jobs/run_fixture.h"
#include "vlm/http.h"

namespace agnav::jobs {
namespace {

// A model that takes candidate 0 twice, then stops.
class CandidateModel : public vlm::HttpTransport {
 public:
  Result<vlm::HttpResponse> Post(const vlm::HttpRequest& request) override {
    const Json body = Json::parse(request.body);
    int steps = 0;
    for (const Json& m : body["messages"]) {
      if (m.value("role", "") != "user" || !m["content"].is_array()) continue;
      for (const Json& part : m["content"]) {
        const std::string text = part.value("text", "");
        if (text.find("Decision step 2") != std::string::npos) steps = 2;
      }
    }
    Json call = {{"id", "c"},
                 {"type", "function"},
                 {"function", steps >= 2 ? Json{{"name", "stop"}, {"arguments", "{}"}}
                                         : Json{{"name", "move_to_candidate"},
                                                {"arguments", "{\"candidate\":0}"}}}};
    Json reply = {
        {"choices",
         {{{"index", 0},
           {"message", {{"role", "assistant"}, {"content", nullptr}, {"tool_calls", {call}}}}}}},
        {"usage", {{"prompt_tokens", 10}, {"completion_tokens", 1}}}};
    vlm::HttpResponse r;
    r.status = 200;
    r.body = reply.dump();
    return r;
  }
};

// The images of a cached request, in the order they were sent.
void CollectImages(const Json& j, std::vector<std::string>* out) {
  if (j.is_object()) {
    if (j.contains("sha256") && j.contains("mime")) out->push_back(j["sha256"]);
    for (const auto& [k, v] : j.items()) CollectImages(v, out);
  } else if (j.is_array()) {
    for (const auto& v : j) CollectImages(v, out);
  }
}

// Runs `root` with the candidate model, writes the HTML report and checks
// that every view it redrew is the JPEG the model was sent; returns how
// many were compared.
int CompareRedrawnViews(const Json& root, const std::string& run_dir, const std::string& out,
                        int views) {
  auto c = RunConfig::FromJson(root, "test.yaml");
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  if (!c.ok()) return 0;
  vlm::OpenAiHooks hooks;
  hooks.transport = std::make_shared<CandidateModel>();
  auto run = jobs::Run(*c, false, hooks);
  EXPECT_TRUE(run.ok()) << run.status().ToString();
  if (!run.ok()) return 0;
  EXPECT_EQ(run->done, 2);
  auto report = report::LoadRunReport(run_dir, std::nullopt);
  EXPECT_TRUE(report.ok()) << report.status().ToString();
  if (!report.ok()) return 0;
  review::HtmlReportOptions o;
  o.out_dir = out;
  auto written_report = review::WriteHtmlReport({*report}, {}, o);
  EXPECT_TRUE(written_report.ok()) << written_report.status().ToString();
  if (!written_report.ok()) return 0;
  EXPECT_EQ((*written_report)["notes"].size(), 0u) << (*written_report)["notes"].dump();
  // The chosen candidate is marked on the page (over the view, not in it).
  auto page = ReadFile(out + "/run0/episode-1.html");
  EXPECT_TRUE(page.ok() && page->find("candidate 0 chosen") != std::string::npos);
  // Every JPEG the report wrote, by name.
  std::map<std::string, std::string> written;
  for (const auto& e : std::filesystem::recursive_directory_iterator(o.out_dir)) {
    if (e.path().extension() != ".jpg") continue;
    auto bytes = ReadFile(e.path().string());
    EXPECT_TRUE(bytes.ok());
    if (bytes.ok()) written[e.path().filename().string()] = Sha256Hex(std::string_view(*bytes));
  }
  auto store = store::RunStore::OpenReadOnly(run_dir + "/run.sqlite");
  auto cache = store::ResponseCache::Open(run_dir + "/responses.sqlite", false);
  EXPECT_TRUE(store.ok() && cache.ok());
  if (!store.ok() || !cache.ok()) return 0;
  int compared = 0;
  for (int64_t id : {1, 2}) {
    auto steps = (*store)->LoadSteps(id);
    EXPECT_TRUE(steps.ok() && steps->size() >= 2u);
    if (!steps.ok()) continue;
    for (const auto& s : *steps) {
      const std::string key = s.vlm_calls[0]["cache_key"];
      auto entry = (*cache)->Get(key, /*peek=*/true);
      EXPECT_TRUE(entry.ok() && entry->has_value());
      if (!entry.ok() || !entry->has_value()) continue;
      std::vector<std::string> sent;
      CollectImages(Json::parse((*entry)->envelope), &sent);
      EXPECT_EQ(int(sent.size()), views);  // the views (no map image)
      for (int v = 0; v < views && v < int(sent.size()); ++v) {
        const std::string name = "ep" + std::to_string(id) + "_s" + std::to_string(s.step) + "_v" +
                                 std::to_string(v) + ".jpg";
        EXPECT_TRUE(written.count(name)) << name;
        EXPECT_EQ(written[name], sent[v]) << name << ": not the image the model was sent";
        ++compared;
      }
    }
  }
  return compared;
}

Json CandidateRun(const std::string& dataset, const std::string& run_dir) {
  return {{"dataset", dataset},
          {"split", "val"},
          {"episodes", {1, 2}},
          {"run_dir", run_dir},
          {"sim", {{"width", 128}, {"height", 128}}},
          {"harness", {{"action", "candidates"}, {"map_image", false}}},
          {"policy",
           {{"type", "openai"},
            {"base_url", "http://model.invalid/v1"},
            {"model", "scripted"},
            {"api_key_env", "AGNAV_HTML_VIEWS_KEY"}}}};
}

TEST_F(RunTest, HtmlViewsAreTheImagesTheModelWasSentCandidatesIncluded) {
  ::setenv("AGNAV_HTML_VIEWS_KEY", "none", 1);
  const std::string run_dir = *dir_ / "cand";
  EXPECT_GE(CompareRedrawnViews(CandidateRun(*dir_ / "ds", run_dir), run_dir, *dir_ / "html", 4),
            16);
}

// The same with every option the views depend on away from its default:
// the rig (3 views, 112 x 96, 100 degrees, camera at 1.4 m), the renderer
// (headlight on, depth clipped at 3.5 m), the JPEG quality and the
// candidate proposer. A report that redrew with default options would
// differ in every image.
TEST_F(RunTest, HtmlViewsFollowTheRunsOwnRenderAndHarnessOptions) {
  ::setenv("AGNAV_HTML_VIEWS_KEY", "none", 1);
  const std::string run_dir = *dir_ / "cand-options";
  Json root = CandidateRun(*dir_ / "ds", run_dir);
  root["sim"] = {
      {"views", 3}, {"width", 112}, {"height", 96}, {"hfov_deg", 100}, {"camera_height_m", 1.4}};
  root["render"] = {{"headlight", true}, {"max_depth_m", 3.5}};
  root["harness"]["jpeg_quality"] = 55;
  root["harness"]["max_candidates"] = 3;
  root["harness"]["candidate_bin_deg"] = 45;
  EXPECT_GE(CompareRedrawnViews(root, run_dir, *dir_ / "html-options", 3), 12);
}

}  // namespace
}  // namespace agnav::jobs
