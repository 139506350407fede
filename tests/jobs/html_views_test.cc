// The HTML report redraws each decision step's views at the stored pose; a
// run whose model chose among numbered candidates gets the candidates drawn
// again, so the pages show exactly the images the model was sent: every
// redrawn JPEG has the SHA-256 the response cache recorded for the request.
#include <filesystem>
#include <map>

#include "agent/http.h"
#include "base/file.h"
#include "base/sha256.h"
#include "jobs/html_report.h"
#include "store/response_cache.h"
#include "store/run_store.h"
#include "tests/jobs/run_fixture.h"

namespace agnav::jobs {
namespace {

// A model that takes candidate 0 twice, then stops.
class CandidateModel : public agent::HttpTransport {
 public:
  Result<agent::HttpResponse> Post(const agent::HttpRequest& request) override {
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
    agent::HttpResponse r;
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

TEST_F(RunTest, HtmlViewsAreTheImagesTheModelWasSentCandidatesIncluded) {
  ::setenv("AGNAV_HTML_VIEWS_KEY", "none", 1);
  Json root = {{"dataset", *dir_ / "ds"},
               {"split", "val"},
               {"episodes", {1, 2}},
               {"run_dir", *dir_ / "cand"},
               {"sim", {{"width", 128}, {"height", 128}}},
               {"harness", {{"action", "candidates"}, {"map_image", false}}},
               {"policy",
                {{"type", "openai"},
                 {"base_url", "http://model.invalid/v1"},
                 {"model", "scripted"},
                 {"api_key_env", "AGNAV_HTML_VIEWS_KEY"}}}};
  auto c = RunConfig::FromJson(root, "test.yaml");
  ASSERT_OK_R(c);
  agent::OpenAiHooks hooks;
  hooks.transport = std::make_shared<CandidateModel>();
  auto run = jobs::Run(*c, false, hooks);
  ASSERT_OK_R(run);
  ASSERT_EQ(run->done, 2);
  auto report = report::LoadRunReport(*dir_ / "cand", std::nullopt);
  ASSERT_OK_R(report);
  HtmlReportOptions o;
  o.out_dir = *dir_ / "html";
  ASSERT_OK_R(WriteHtmlReport({*report}, {}, o));
  // Every JPEG the report wrote, by name.
  std::map<std::string, std::string> written;
  for (const auto& e : std::filesystem::recursive_directory_iterator(o.out_dir)) {
    if (e.path().extension() != ".jpg") continue;
    auto bytes = ReadFile(e.path().string());
    ASSERT_OK_R(bytes);
    written[e.path().filename().string()] = Sha256Hex(std::string_view(*bytes));
  }
  auto store = store::RunStore::OpenReadOnly(*dir_ / "cand/run.sqlite");
  ASSERT_OK_R(store);
  auto cache = store::ResponseCache::Open(*dir_ / "cand/responses.sqlite", false);
  ASSERT_OK_R(cache);
  int compared = 0;
  for (int64_t id : {1, 2}) {
    auto steps = (*store)->LoadSteps(id);
    ASSERT_OK_R(steps);
    ASSERT_GE(steps->size(), 2u);
    for (const auto& s : *steps) {
      const std::string key = s.vlm_calls[0]["cache_key"];
      auto entry = (*cache)->Get(key, /*peek=*/true);
      ASSERT_OK_R(entry);
      ASSERT_TRUE(entry->has_value());
      std::vector<std::string> sent;
      CollectImages(Json::parse((*entry)->envelope), &sent);
      ASSERT_EQ(sent.size(), 4u);  // the 4 views (no map image)
      for (int v = 0; v < 4; ++v) {
        const std::string name = "ep" + std::to_string(id) + "_s" + std::to_string(s.step) + "_v" +
                                 std::to_string(v) + ".jpg";
        ASSERT_TRUE(written.count(name)) << name;
        EXPECT_EQ(written[name], sent[v]) << name << ": not the image the model was sent";
        ++compared;
      }
    }
  }
  EXPECT_GE(compared, 16);
}

}  // namespace
}  // namespace agnav::jobs
