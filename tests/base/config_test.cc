#include "base/config.h"

#include "base/file.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

TEST(ConfigTest, ReadsTypedValuesAndRejectsUnknownKeys) {
  testing::TempDir dir;
  std::string path = dir / "run.yaml";
  ASSERT_OK(WriteFileAtomic(path, std::string("sim:\n  views: 4\n  widht: 512\n  hfov_deg: 90.5\n"
                                              "name: demo\nflag: true\n")));
  auto root = LoadConfigFile(path);
  ASSERT_OK_R(root);
  ConfigReader top(*root, path);
  std::string name;
  bool flag = false;
  ASSERT_OK(top.Get("name", &name));
  ASSERT_OK(top.Get("flag", &flag));
  EXPECT_EQ(name, "demo");
  EXPECT_TRUE(flag);
  auto sim = top.Child("sim");
  ASSERT_OK_R(sim);
  int views = 0, width = 256;
  double hfov = 0;
  ASSERT_OK(sim->Get("views", &views));
  ASSERT_OK(sim->Get("width", &width));  // absent: default kept
  ASSERT_OK(sim->Get("hfov_deg", &hfov));
  EXPECT_EQ(views, 4);
  EXPECT_EQ(width, 256);
  EXPECT_DOUBLE_EQ(hfov, 90.5);
  ASSERT_OK(top.Finish());
  Status s = sim->Finish();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), path + ": unknown key 'sim.widht'");
}

TEST(ConfigTest, TypeErrorsNameTheKey) {
  auto root = ParseYaml("sim: {views: four}", "c.yaml");
  ASSERT_OK_R(root);
  ConfigReader r(*root, "c.yaml");
  auto sim = r.Child("sim");
  int views = 0;
  Status s = sim->Get("views", &views);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("'sim.views' must be an integer"), std::string::npos) << s.message();
}

TEST(ConfigTest, ParseErrorsNameFileAndLine) {
  auto root = ParseYaml("a: 1\nb: [1, 2\n", "bad.yaml");
  ASSERT_FALSE(root.ok());
  EXPECT_NE(root.status().message().find("bad.yaml: line"), std::string::npos);
  auto dup = ParseYaml("a: 1\na: 2\n", "dup.yaml");
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.status().message().find("duplicate key 'a'"), std::string::npos);
}

TEST(ConfigTest, OverridesSetNestedValues) {
  Json root = Json::object();
  ASSERT_OK(ApplyOverride(&root, "sim.width=1024"));
  ASSERT_OK(ApplyOverride(&root, "policy.model=gpt-5.5"));
  ASSERT_OK(ApplyOverride(&root, "harness.tools=[query_depth, stop]"));
  EXPECT_EQ(root["sim"]["width"], 1024);
  EXPECT_EQ(root["policy"]["model"], "gpt-5.5");
  EXPECT_EQ(root["harness"]["tools"].size(), 2u);
  EXPECT_FALSE(ApplyOverride(&root, "noequals").ok());
  EXPECT_FALSE(ApplyOverride(&root, "sim.width.x=1").ok());  // inside a number
}

}  // namespace
}  // namespace agnav
