// SPDX-License-Identifier: GPL-3.0-or-later
// Minimal test harness: CHECK records a failure with file and line and goes
// on; main() ends with the plain "N passed, N failed" line CTest's log shows.
#ifndef VMO_TEST_SUPPORT_H
#define VMO_TEST_SUPPORT_H

#include <cstdio>
#include <cstdlib>

namespace vmo_test {
inline int& passed() { static int n = 0; return n; }
inline int& failed() { static int n = 0; return n; }
inline void check(bool ok, const char* what, const char* file, int line)
{
  if(ok) { ++passed(); return; }
  ++failed();
  std::printf("FAILED %s:%d: %s\n", file, line, what);
}
inline int finish()
{
  std::printf("%d passed, %d failed\n", passed(), failed());
  return failed() == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
} // namespace vmo_test

#define CHECK(cond) ::vmo_test::check(bool(cond), #cond, __FILE__, __LINE__)
#define CHECK_MSG(cond, ...)                                    \
  do {                                                          \
    const bool vmo_ok_ = bool(cond);                            \
    ::vmo_test::check(vmo_ok_, #cond, __FILE__, __LINE__);      \
    if(!vmo_ok_) { std::printf("    "); std::printf(__VA_ARGS__); std::printf("\n"); } \
  } while(0)

#endif
