#include <gtest/gtest.h>

#include "core/rng.h"

TEST(Rng, UniformInUnitInterval) {
  vslcuts::Rng r = vslcuts::Rng::forKey(1, 2, 3);
  for (int i = 0; i < 100000; ++i) {
    float u = r.uniform();
    ASSERT_GE(u, 0.0f);
    ASSERT_LT(u, 1.0f);
  }
}
