// A fault for tests: loaded into a `herdlab serve` with LD_PRELOAD, it makes SQLite's default
// file system (VFS) refuse every write, sync and truncate while the file named by
// $HERDLAB_TEST_READONLY_FLAG exists, as a database on a file system that was remounted
// read-only does (the write fails, SQLITE_IOERR_WRITE); reads go on. Removing the file
// ends the fault. Nothing of herdlab knows about it.
#include <sqlite3.h>
#include <sys/stat.h>

#include <cstdlib>
#include <cstring>

namespace {

sqlite3_vfs* real_vfs = nullptr;
sqlite3_vfs fault_vfs;
const char* flag_path = nullptr;

bool refusing() {
  struct stat st {};
  return flag_path != nullptr && stat(flag_path, &st) == 0;
}

// our file: the methods below, then the real VFS's file in the rest of the allocation
struct FaultFile {
  sqlite3_file base;
  sqlite3_file* real() { return reinterpret_cast<sqlite3_file*>(this + 1); }
};
FaultFile* of(sqlite3_file* f) { return reinterpret_cast<FaultFile*>(f); }

int faultClose(sqlite3_file* f) {
  sqlite3_file* r = of(f)->real();
  return r->pMethods ? r->pMethods->xClose(r) : SQLITE_OK;
}
int faultRead(sqlite3_file* f, void* buf, int n, sqlite3_int64 off) {
  return of(f)->real()->pMethods->xRead(of(f)->real(), buf, n, off);
}
int faultWrite(sqlite3_file* f, const void* buf, int n, sqlite3_int64 off) {
  if (refusing()) return SQLITE_IOERR_WRITE;
  return of(f)->real()->pMethods->xWrite(of(f)->real(), buf, n, off);
}
int faultTruncate(sqlite3_file* f, sqlite3_int64 size) {
  if (refusing()) return SQLITE_IOERR_TRUNCATE;
  return of(f)->real()->pMethods->xTruncate(of(f)->real(), size);
}
int faultSync(sqlite3_file* f, int flags) {
  if (refusing()) return SQLITE_IOERR_FSYNC;
  return of(f)->real()->pMethods->xSync(of(f)->real(), flags);
}
int faultFileSize(sqlite3_file* f, sqlite3_int64* size) { return of(f)->real()->pMethods->xFileSize(of(f)->real(), size); }
int faultLock(sqlite3_file* f, int level) { return of(f)->real()->pMethods->xLock(of(f)->real(), level); }
int faultUnlock(sqlite3_file* f, int level) { return of(f)->real()->pMethods->xUnlock(of(f)->real(), level); }
int faultCheckReservedLock(sqlite3_file* f, int* out) {
  return of(f)->real()->pMethods->xCheckReservedLock(of(f)->real(), out);
}
int faultFileControl(sqlite3_file* f, int op, void* arg) {
  return of(f)->real()->pMethods->xFileControl(of(f)->real(), op, arg);
}
int faultSectorSize(sqlite3_file* f) { return of(f)->real()->pMethods->xSectorSize(of(f)->real()); }
int faultDeviceCharacteristics(sqlite3_file* f) {
  return of(f)->real()->pMethods->xDeviceCharacteristics(of(f)->real());
}
int faultShmMap(sqlite3_file* f, int region, int size, int extend, void volatile** out) {
  return of(f)->real()->pMethods->xShmMap(of(f)->real(), region, size, extend, out);
}
int faultShmLock(sqlite3_file* f, int offset, int n, int flags) {
  return of(f)->real()->pMethods->xShmLock(of(f)->real(), offset, n, flags);
}
void faultShmBarrier(sqlite3_file* f) { of(f)->real()->pMethods->xShmBarrier(of(f)->real()); }
int faultShmUnmap(sqlite3_file* f, int del) { return of(f)->real()->pMethods->xShmUnmap(of(f)->real(), del); }
int faultFetch(sqlite3_file* f, sqlite3_int64 off, int n, void** out) {
  return of(f)->real()->pMethods->xFetch(of(f)->real(), off, n, out);
}
int faultUnfetch(sqlite3_file* f, sqlite3_int64 off, void* p) {
  return of(f)->real()->pMethods->xUnfetch(of(f)->real(), off, p);
}

const sqlite3_io_methods fault_methods = {
    3,           faultClose,     faultRead,         faultWrite,  faultTruncate,   faultSync,
    faultFileSize, faultLock,    faultUnlock,       faultCheckReservedLock,      faultFileControl,
    faultSectorSize, faultDeviceCharacteristics, faultShmMap, faultShmLock, faultShmBarrier,
    faultShmUnmap, faultFetch,   faultUnfetch,
};

int faultOpen(sqlite3_vfs*, sqlite3_filename name, sqlite3_file* f, int flags, int* out_flags) {
  FaultFile* file = of(f);
  std::memset(file->real(), 0, static_cast<std::size_t>(real_vfs->szOsFile));
  const int rc = real_vfs->xOpen(real_vfs, name, file->real(), flags, out_flags);
  // (xClose is called even when xOpen failed: it closes the real file only if that opened)
  file->base.pMethods = &fault_methods;
  return rc;
}
int faultDelete(sqlite3_vfs*, const char* name, int sync_dir) {
  if (refusing()) return SQLITE_IOERR_DELETE;
  return real_vfs->xDelete(real_vfs, name, sync_dir);
}
int faultAccess(sqlite3_vfs*, const char* name, int flags, int* out) { return real_vfs->xAccess(real_vfs, name, flags, out); }
int faultFullPathname(sqlite3_vfs*, const char* name, int n, char* out) {
  return real_vfs->xFullPathname(real_vfs, name, n, out);
}

struct Install {
  Install() {
    flag_path = std::getenv("HERDLAB_TEST_READONLY_FLAG");
    real_vfs = sqlite3_vfs_find(nullptr);
    if (real_vfs == nullptr || flag_path == nullptr) return;
    fault_vfs = *real_vfs;  // randomness, sleep, time and the rest as they are
    fault_vfs.zName = "herdlab-test-readonly";
    fault_vfs.szOsFile = static_cast<int>(sizeof(FaultFile)) + real_vfs->szOsFile;
    fault_vfs.pNext = nullptr;
    fault_vfs.xOpen = faultOpen;
    fault_vfs.xDelete = faultDelete;
    fault_vfs.xAccess = faultAccess;
    fault_vfs.xFullPathname = faultFullPathname;
    sqlite3_vfs_register(&fault_vfs, /*makeDflt=*/1);
  }
} install;

}  // namespace
