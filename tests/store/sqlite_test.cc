#include "store/sqlite.h"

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

}  // namespace
}  // namespace agnav::store
