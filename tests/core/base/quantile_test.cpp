#include "perfuse/base/quantile.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace {

TEST(Quantile, IsTheElementOfRankFloorQNOfTheSortedValues) {
  // Second method: a full sort, the rank min(n − 1, floor(q n)) read off it.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> uniform(-3.0f, 7.0f);
  for (const std::size_t n : {1u, 2u, 7u, 100u, 1001u}) {
    std::vector<float> values(n);
    for (auto& v : values)
      v = uniform(rng);
    std::vector<float> sorted = values;
    std::sort(sorted.begin(), sorted.end());
    for (const double q : {0.0, 0.25, 0.5, 0.9, 0.99, 0.995, 1.0}) {
      const std::size_t rank = std::min(n - 1, static_cast<std::size_t>(std::floor(q * double(n))));
      EXPECT_EQ(perfuse::quantile(values, q), sorted[rank]) << n << " " << q;
    }
  }
}

TEST(Quantile, EndsAndNoValues) {
  const std::vector<double> v = {4, -1, 9, 2};
  EXPECT_EQ(perfuse::quantile(v, 0.0), -1.0);
  EXPECT_EQ(perfuse::quantile(v, 1.0), 9.0);  // rank n clamps to the largest
  EXPECT_EQ(perfuse::quantile(v, 0.5), 4.0);  // rank 2 of {-1, 2, 4, 9}
  EXPECT_EQ(perfuse::quantile(v, 2.0), 9.0);  // q clamped to [0, 1]
  EXPECT_TRUE(std::isnan(perfuse::quantile(std::vector<double>{}, 0.5)));
  EXPECT_EQ(v, (std::vector<double>{4, -1, 9, 2}));  // the caller's values untouched
}

}  // namespace
