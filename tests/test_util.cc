#include "tests/test_util.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "base/file.h"

namespace agnav::testing {

TempDir::TempDir() {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp ? tmp : "/tmp") + "/agnav-test-XXXXXX";
  char* made = ::mkdtemp(pattern.data());
  if (made == nullptr) std::abort();
  path_ = made;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string SharedData(const std::string& rel) {
  return std::filesystem::absolute(std::string(AGNAV_SHARED_DATA) + "/" + rel)
      .lexically_normal()
      .string();
}

RunResult RunAgnav(const std::string& args) {
  TempDir dir;
  std::string cmd = std::string("'") + AGNAV_BINARY + "' " + args + " >" + dir.path() + "/out 2>" +
                    dir.path() + "/err";
  RunResult r;
  int status = std::system(cmd.c_str());
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadFile(dir.path() + "/out").value();
  r.err = ReadFile(dir.path() + "/err").value();
  return r;
}

}  // namespace agnav::testing
