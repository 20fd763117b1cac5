#pragma once
// Shared helpers of the libFuzzer targets: a failed property is a crash (abort with a message),
// so libFuzzer records the input that broke it.

#include <cstdio>
#include <cstdlib>

#define COVPROP_FUZZ_CHECK(cond, what)                                              \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::fprintf(stderr, "fuzz property failed: %s (%s:%d)\n", what, __FILE__, \
                   __LINE__);                                                       \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)
