#include "base/progress.h"

#include "base/file.h"
#include "tests/test_util.h"

namespace agnav {
namespace {

TEST(ProgressTest, LineShowsCountRateAndEta) {
  std::string bar = Progress::FormatLine("episodes", 25, 100, 10.0, /*bar=*/true);
  EXPECT_NE(bar.find("[======>"), std::string::npos) << bar;
  EXPECT_NE(bar.find("25/100 2.5/s"), std::string::npos) << bar;
  EXPECT_NE(bar.find("ETA 0:30"), std::string::npos) << bar;
  std::string plain = Progress::FormatLine("episodes", 100, 100, 4000.0, /*bar=*/false);
  EXPECT_EQ(plain.find('['), std::string::npos);
  EXPECT_NE(plain.find("elapsed 1:06:40 ETA 0:00"), std::string::npos) << plain;
  // Resumed: 50 of the 75 done were skipped, so the rate is 25 in 10 s and
  // the remaining 25 take 10 s more; the detail follows.
  std::string resumed = Progress::FormatLine("episodes", 75, 100, 10.0, false, 50, "$1.50");
  EXPECT_NE(resumed.find("75/100 2.5/s elapsed 0:10 ETA 0:10  $1.50"), std::string::npos)
      << resumed;
}

// During an outage (issue 33, defect 6) the line says the run is paused
// where the ETA would grow without bound ("ETA 5:11:36"), and the time
// paused is left out of the rate: 25 done in 10 s of work, 50 s paused.
TEST(ProgressTest, APausedRunSaysSoInsteadOfAnEta) {
  const std::string why = "paused: provider unavailable since 2026-12-25T01:00:00Z";
  std::string line = Progress::FormatLine("episodes", 25, 100, 60.0, false, 0, "", why, 50.0);
  EXPECT_NE(line.find("25/100 2.5/s elapsed 1:00 " + why), std::string::npos) << line;
  EXPECT_EQ(line.find("ETA"), std::string::npos) << line;
  // Resumed: the rate still leaves out the pause.
  line = Progress::FormatLine("episodes", 25, 100, 60.0, false, 0, "", "", 50.0);
  EXPECT_NE(line.find("2.5/s elapsed 1:00 ETA 0:30"), std::string::npos) << line;
}

TEST(ProgressTest, PlainModeWritesWholeLines) {
  testing::TempDir dir;
  std::FILE* f = std::fopen((dir / "log").c_str(), "w");
  {
    Progress::Options o;
    o.force_tty = 0;
    o.plain_interval_s = 0;  // every Add prints
    o.out = f;
    Progress p("scenes", 3, o);
    p.Add();
    p.Add();
    p.Add();
  }
  std::fclose(f);
  std::string log = *ReadFile(dir / "log");
  EXPECT_EQ(log.find('\r'), std::string::npos);
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 4);  // 3 updates + final
  EXPECT_NE(log.find("scenes 3/3"), std::string::npos) << log;
}

}  // namespace
}  // namespace agnav
