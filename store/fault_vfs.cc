#include "store/fault_vfs.h"

#include <sqlite3.h>

#include <atomic>
#include <cstring>
#include <mutex>

namespace agnav::store {
namespace {

std::mutex g_mu;
StoreFaults g_faults;             // guarded by g_mu
std::atomic<bool> g_armed{false};
std::atomic<long> g_writes_left{-1};
sqlite3_vfs* g_base = nullptr;

struct FaultFile {
  sqlite3_file base;  // must be first: SQLite sees this struct as a sqlite3_file
  sqlite3_file* real;
  char* name;  // sqlite3_malloc'ed copy ("" for temp files)
};

sqlite3_file* Real(sqlite3_file* f) { return reinterpret_cast<FaultFile*>(f)->real; }
// Whether faults apply to `f` now (the match is by the faults armed now,
// not those of when the file was opened).
bool Armed(sqlite3_file* f) {
  if (!g_armed) return false;
  std::lock_guard<std::mutex> lock(g_mu);
  const char* name = reinterpret_cast<FaultFile*>(f)->name;
  return g_faults.path_part.empty() || std::strstr(name, g_faults.path_part.c_str()) != nullptr;
}

int Close(sqlite3_file* f) {
  sqlite3_file* real = Real(f);
  int rc = real->pMethods ? real->pMethods->xClose(real) : SQLITE_OK;
  sqlite3_free(real);
  sqlite3_free(reinterpret_cast<FaultFile*>(f)->name);
  return rc;
}
int Read(sqlite3_file* f, void* p, int n, sqlite3_int64 off) {
  return Real(f)->pMethods->xRead(Real(f), p, n, off);
}
int Write(sqlite3_file* f, const void* p, int n, sqlite3_int64 off) {
  if (Armed(f)) {
    long left = g_writes_left.load();
    if (left == 0) return SQLITE_FULL;
    if (left > 0) g_writes_left.fetch_sub(1);
  }
  return Real(f)->pMethods->xWrite(Real(f), p, n, off);
}
int Truncate(sqlite3_file* f, sqlite3_int64 size) {
  return Real(f)->pMethods->xTruncate(Real(f), size);
}
int Sync(sqlite3_file* f, int flags) {
  if (Armed(f)) {
    std::lock_guard<std::mutex> lock(g_mu);
    if (g_faults.fail_syncs) return SQLITE_IOERR_FSYNC;
  }
  return Real(f)->pMethods->xSync(Real(f), flags);
}
int FileSize(sqlite3_file* f, sqlite3_int64* size) {
  return Real(f)->pMethods->xFileSize(Real(f), size);
}
int Lock(sqlite3_file* f, int l) { return Real(f)->pMethods->xLock(Real(f), l); }
int Unlock(sqlite3_file* f, int l) { return Real(f)->pMethods->xUnlock(Real(f), l); }
int CheckReservedLock(sqlite3_file* f, int* out) {
  return Real(f)->pMethods->xCheckReservedLock(Real(f), out);
}
int FileControl(sqlite3_file* f, int op, void* arg) {
  return Real(f)->pMethods->xFileControl(Real(f), op, arg);
}
int SectorSize(sqlite3_file* f) { return Real(f)->pMethods->xSectorSize(Real(f)); }
int DeviceCharacteristics(sqlite3_file* f) {
  return Real(f)->pMethods->xDeviceCharacteristics(Real(f));
}
int ShmMap(sqlite3_file* f, int pg, int sz, int extend, void volatile** pp) {
  return Real(f)->pMethods->xShmMap(Real(f), pg, sz, extend, pp);
}
int ShmLock(sqlite3_file* f, int offset, int n, int flags) {
  return Real(f)->pMethods->xShmLock(Real(f), offset, n, flags);
}
void ShmBarrier(sqlite3_file* f) { Real(f)->pMethods->xShmBarrier(Real(f)); }
int ShmUnmap(sqlite3_file* f, int del) { return Real(f)->pMethods->xShmUnmap(Real(f), del); }
int Fetch(sqlite3_file* f, sqlite3_int64 off, int amt, void** pp) {
  return Real(f)->pMethods->xFetch(Real(f), off, amt, pp);
}
int Unfetch(sqlite3_file* f, sqlite3_int64 off, void* p) {
  return Real(f)->pMethods->xUnfetch(Real(f), off, p);
}

const sqlite3_io_methods kMethods = {
    3,           Close,   Read,      Write,    Truncate, Sync,      FileSize,
    Lock,        Unlock,  CheckReservedLock, FileControl, SectorSize, DeviceCharacteristics,
    ShmMap,      ShmLock, ShmBarrier, ShmUnmap, Fetch,   Unfetch};

int Open(sqlite3_vfs*, const char* name, sqlite3_file* f, int flags, int* out_flags) {
  FaultFile* ff = reinterpret_cast<FaultFile*>(f);
  ff->real = static_cast<sqlite3_file*>(sqlite3_malloc(g_base->szOsFile));
  if (ff->real == nullptr) return SQLITE_NOMEM;
  std::memset(ff->real, 0, g_base->szOsFile);
  int rc = g_base->xOpen(g_base, name, ff->real, flags, out_flags);
  if (rc != SQLITE_OK) {
    sqlite3_free(ff->real);
    ff->base.pMethods = nullptr;
    return rc;
  }
  ff->name = sqlite3_mprintf("%s", name != nullptr ? name : "");
  ff->base.pMethods = &kMethods;
  return SQLITE_OK;
}

int Delete(sqlite3_vfs*, const char* name, int sync) {
  return g_base->xDelete(g_base, name, sync);
}
int Access(sqlite3_vfs*, const char* name, int flags, int* out) {
  return g_base->xAccess(g_base, name, flags, out);
}
int FullPathname(sqlite3_vfs*, const char* name, int n, char* out) {
  return g_base->xFullPathname(g_base, name, n, out);
}
void* DlOpen(sqlite3_vfs*, const char* f) { return g_base->xDlOpen(g_base, f); }
void DlError(sqlite3_vfs*, int n, char* m) { g_base->xDlError(g_base, n, m); }
void (*DlSym(sqlite3_vfs*, void* h, const char* s))(void) { return g_base->xDlSym(g_base, h, s); }
void DlClose(sqlite3_vfs*, void* h) { g_base->xDlClose(g_base, h); }
int Randomness(sqlite3_vfs*, int n, char* out) { return g_base->xRandomness(g_base, n, out); }
int Sleep(sqlite3_vfs*, int us) { return g_base->xSleep(g_base, us); }
int CurrentTime(sqlite3_vfs*, double* t) { return g_base->xCurrentTime(g_base, t); }
int GetLastError(sqlite3_vfs*, int n, char* m) {
  return g_base->xGetLastError ? g_base->xGetLastError(g_base, n, m) : 0;
}
int CurrentTimeInt64(sqlite3_vfs*, sqlite3_int64* t) {
  return g_base->xCurrentTimeInt64(g_base, t);
}

void Install() {
  static std::once_flag once;
  std::call_once(once, [] {
    g_base = sqlite3_vfs_find(nullptr);
    static sqlite3_vfs vfs = {
        2,           static_cast<int>(sizeof(FaultFile)), g_base->mxPathname, nullptr,
        "agnav-faults", nullptr,  Open,   Delete,   Access, FullPathname,
        DlOpen,      DlError,     DlSym,  DlClose,  Randomness, Sleep,
        CurrentTime, GetLastError, CurrentTimeInt64, nullptr, nullptr, nullptr};
    sqlite3_vfs_register(&vfs, /*makeDflt=*/1);
  });
}

}  // namespace

void SetStoreFaults(const StoreFaults& faults) {
  Install();
  std::lock_guard<std::mutex> lock(g_mu);
  g_faults = faults;
  g_writes_left = faults.writes_before_full;
  g_armed = true;
}

void ClearStoreFaults() {
  std::lock_guard<std::mutex> lock(g_mu);
  g_armed = false;
  g_faults = StoreFaults();
  g_writes_left = -1;
}

}  // namespace agnav::store
