// test_devices_aoa's main: the umockdev tests need libumockdev-preload.so loaded before libc's
// users, which only LD_PRELOAD at exec time gives. So the binary re-executes itself once with it
// (what umockdev-wrapper does), unless it lists tests for CTest or the library is absent; tests
// that need the preload skip when it is missing.
#include <gtest/gtest.h>

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <string>

namespace {

bool listing_tests(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--gtest_list_tests") == 0) return true;
  return false;
}

bool preload_loaded() {
  const char* preload = std::getenv("LD_PRELOAD");
  return preload != nullptr && std::strstr(preload, "libumockdev-preload") != nullptr;
}

void reexec_with_preload(char** argv) {
  if (std::getenv("AVE_AOA_NO_REEXEC") != nullptr) return;  // already tried once
  void* lib = dlopen(AVE_UMOCKDEV_PRELOAD, RTLD_LAZY | RTLD_NOLOAD);
  if (lib == nullptr) lib = dlopen(AVE_UMOCKDEV_PRELOAD, RTLD_LAZY);
  if (lib == nullptr) return;  // not installed: the umockdev tests skip
  dlclose(lib);
  std::string preload = AVE_UMOCKDEV_PRELOAD;
  if (const char* old = std::getenv("LD_PRELOAD"); old != nullptr && *old != '\0') preload += std::string(":") + old;
  setenv("LD_PRELOAD", preload.c_str(), 1);
  setenv("AVE_AOA_NO_REEXEC", "1", 1);
  // Under ASan the preload library comes first on purpose; umockdev forwards to libc itself.
  std::string asan = "verify_asan_link_order=0";
  if (const char* old = std::getenv("ASAN_OPTIONS"); old != nullptr && *old != '\0') asan += std::string(":") + old;
  setenv("ASAN_OPTIONS", asan.c_str(), 1);
  execv("/proc/self/exe", argv);
  // exec failed: run without the preload; the umockdev tests skip.
}

} // namespace

int main(int argc, char** argv) {
  if (!preload_loaded() && !listing_tests(argc, argv)) reexec_with_preload(argv);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
