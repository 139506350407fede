#include "store/sqlite.h"

#include <chrono>
#include <thread>

#include "base/file.h"

#include "tests/test_util.h"

namespace agnav::store {
namespace {

const std::vector<Db::Migration> kV2 = {
    {1, "CREATE TABLE t (k TEXT PRIMARY KEY, v INTEGER);"},
    {2, "ALTER TABLE t ADD COLUMN w REAL;"},
};

TEST(SqliteTest, MigrationsRunOnceAndInOrder) {
  testing::TempDir dir;
  std::string path = dir / "db.sqlite";
  {
    auto db = Db::Open(path, {});
    ASSERT_OK_R(db);
    ASSERT_OK((*db)->Migrate({kV2[0]}, "test"));
    EXPECT_EQ(*(*db)->SchemaVersion("test"), 1);
  }
  auto db = Db::Open(path, {});
  ASSERT_OK_R(db);
  ASSERT_OK((*db)->Migrate(kV2, "test"));
  ASSERT_OK((*db)->Migrate(kV2, "test"));  // idempotent
  EXPECT_EQ(*(*db)->SchemaVersion("test"), 2);
  auto ins = (*db)->Prepare("INSERT INTO t(k, v, w) VALUES (?, ?, ?)");
  ASSERT_OK_R(ins);
  ins->Bind(1, "a").Bind(2, int64_t(7)).Bind(3, 0.5);
  ASSERT_OK(ins->Run());
  // A database from a newer agnav is refused with a clear message.
  Status s = (*db)->Migrate({kV2[0]}, "test");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("newer than this agnav"), std::string::npos);
}

// Two processes making one file at once (two shards opening one spending
// ledger): both read version 0, then wait for the write lock; the second
// to get it finds the schema made and must not make it again.
TEST(SqliteTest, ConcurrentMigrationsOfOneFileBothSucceed) {
  testing::TempDir dir;
  const std::string path = dir / "db.sqlite";
  auto holder = Db::Open(path, {});
  ASSERT_OK_R(holder);
  ASSERT_OK_R((*holder)->SchemaVersion("test"));  // schema_version exists: reading needs no lock
  ASSERT_OK((*holder)->ExecScript("BEGIN IMMEDIATE"));
  Status a, b;
  auto migrate = [&](Status* out) {
    auto db = Db::Open(path, {});
    *out = db.ok() ? (*db)->Migrate(kV2, "test") : db.status();
  };
  std::thread ta(migrate, &a), tb(migrate, &b);
  // By then both have (almost surely: the old code failed every time here)
  // read version 0 and wait on BEGIN IMMEDIATE (busy timeout 30 s).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const Status commit = (*holder)->ExecScript("COMMIT");
  ta.join();
  tb.join();
  ASSERT_TRUE(commit.ok()) << commit.ToString();
  EXPECT_TRUE(a.ok()) << a.ToString();
  EXPECT_TRUE(b.ok()) << b.ToString();
  EXPECT_EQ(*(*holder)->SchemaVersion("test"), 2);
}

TEST(SqliteTest, TransactionRollsBackUnlessCommitted) {
  testing::TempDir dir;
  auto db = Db::Open(dir / "db.sqlite", {});
  ASSERT_OK_R(db);
  ASSERT_OK((*db)->Migrate(kV2, "test"));
  {
    auto txn = Transaction::Begin(db->get());
    ASSERT_OK_R(txn);
    auto ins = (*db)->Prepare("INSERT INTO t(k, v) VALUES ('x', 1)");
    ASSERT_OK((*ins).Run());
  }  // no commit
  auto q = (*db)->Prepare("SELECT COUNT(*) FROM t");
  ASSERT_TRUE(*q->Step());
  EXPECT_EQ(q->ColumnInt(0), 0);
  {
    auto txn = Transaction::Begin(db->get());
    auto ins = (*db)->Prepare("INSERT INTO t(k, v) VALUES ('x', 1)");
    ASSERT_OK((*ins).Run());
    ASSERT_OK(txn->Commit());
  }
  q->Reset();
  ASSERT_TRUE(*q->Step());
  EXPECT_EQ(q->ColumnInt(0), 1);
}

TEST(SqliteTest, ErrorsNameTheDatabaseFile) {
  testing::TempDir dir;
  auto db = Db::Open(dir / "db.sqlite", {});
  ASSERT_OK_R(db);
  auto bad = (*db)->Prepare("SELECT * FROM no_such_table");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("db.sqlite"), std::string::npos);
  EXPECT_NE(bad.status().message().find("no such table"), std::string::npos);
  Db::Options ro;
  ro.create = false;
  EXPECT_FALSE(Db::Open(dir / "absent.sqlite", ro).ok());
}

// Regression: every SQLite error used to read as an I/O error, so a busy
// database (retry) could not be told from a corrupt one (stop).
TEST(SqliteTest, ResultCodesMapToStatusCodes) {
  testing::TempDir dir;
  std::string path = dir / "db.sqlite";
  auto a = Db::Open(path, {});
  ASSERT_OK_R(a);
  ASSERT_OK((*a)->Migrate(kV2, "test"));
  Db::Options quick;
  quick.busy_timeout_ms = 10;
  auto b = Db::Open(path, quick);
  ASSERT_OK_R(b);
  auto txn = Transaction::Begin(a->get());
  ASSERT_OK_R(txn);
  auto busy = Transaction::Begin(b->get());  // a holds the write lock
  ASSERT_FALSE(busy.ok());
  EXPECT_EQ(busy.status().code(), Status::Code::kUnavailable) << busy.status().ToString();
  ASSERT_OK(txn->Commit());

  auto ins = (*a)->Prepare("INSERT INTO t(k, v) VALUES ('x', 1)");
  ASSERT_OK((*ins).Run());
  ins->Reset();
  Status dup = ins->Run();
  EXPECT_EQ(dup.code(), Status::Code::kAlreadyExists) << dup.ToString();

  // Not a database at all.
  std::string junk = dir / "junk.sqlite";
  ASSERT_OK(WriteFileAtomic(junk, std::string(4096, 'x')));
  auto j = Db::Open(junk, {});
  Status s = j.ok() ? (*j)->ExecScript("SELECT * FROM sqlite_master;") : j.status();
  EXPECT_EQ(s.code(), Status::Code::kDataLoss) << s.ToString();
  EXPECT_NE(s.message().find(junk + " is damaged"), std::string::npos) << s.message();
  // A full disk is not a quota (exit 4 is the API's): an I/O error, exit 1.
  EXPECT_EQ(Db::CodeFor(13 /* SQLITE_FULL */), Status::Code::kIoError);
  EXPECT_EQ(Db::CodeFor(9 /* SQLITE_INTERRUPT */), Status::Code::kCancelled);
}

}  // namespace
}  // namespace agnav::store
