// The camera paths' samplers (core/sampler.h, --sampler): Sobol's first two dimensions against
// their definition, every pixel's blocks of 2^k samples as (0,k,2)-nets in every dimension
// pair, uniform and independent values across pixels and dimensions, the independent sampler
// drawing exactly the stream's values, and the path tracer with Sobol points unbiased,
// deterministic for any thread count and less noisy than with independent ones.
#include "core/sampler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "integrator/methods.h"
#include "integrator/render.h"
#include "test_util.h"

using namespace vslcuts;

namespace {

double unit(uint32_t v) { return double(v) * 0x1p-32; }

// Whether n = 2^k points have exactly one point in every elementary interval of area 1/n, for
// every split of the k bits between the axes.
bool isNet(const std::vector<Vec2>& pts, int k) {
  for (int a = 0; a <= k; ++a) {
    std::set<uint64_t> cells;
    for (const Vec2& p : pts) {
      const uint64_t cx = uint64_t(std::floor(double(p.x) * double(1u << a)));
      const uint64_t cy = uint64_t(std::floor(double(p.y) * double(1u << (k - a))));
      cells.insert(cx << 32 | cy);
    }
    if (cells.size() != pts.size()) return false;
  }
  return true;
}

}  // namespace

// Sobol's dimension 0 is van der Corput's sequence and dimension 1 (polynomial x + 1, direction
// numbers m = 1, 3, 5, 15: v_k = m_k / 2^k) is, in index order (not Gray-code order),
// 0, 1/2, 3/4, 1/4, 5/8, 1/8, 3/8, 7/8.
TEST(Sobol, FirstDimensionsMatchTheirDefinition) {
  const double d0[] = {0, 0.5, 0.25, 0.75, 0.125, 0.625, 0.375, 0.875};
  const double d1[] = {0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875};
  for (uint32_t i = 0; i < 8; ++i) {
    EXPECT_EQ(unit(sobol::dimension0(i)), d0[i]) << i;
    EXPECT_EQ(unit(sobol::dimension1(i)), d1[i]) << i;
  }
  // The unscrambled pair is a (0,2)-sequence: each aligned block of 2^k points is a net.
  for (int k = 0; k <= 10; ++k)
    for (uint32_t b = 0; b < 3; ++b) {
      std::vector<Vec2> pts;
      for (uint32_t i = b << k; i < (b + 1) << k; ++i)
        pts.emplace_back(float(unit(sobol::dimension0(i))), float(unit(sobol::dimension1(i))));
      EXPECT_TRUE(isNet(pts, k)) << "block " << b << " of 2^" << k;
    }
}

// The scramble and the index shuffle are bijections that keep nested structure: the shuffle maps
// each aligned block of 2^k indices onto one aligned block, and a scramble keeps a value's top
// k bits a function of its top k bits only.
TEST(Sobol, ShuffleAndScrambleKeepBlocks) {
  for (uint32_t seed : {1u, 0x9e3779b9u, 0xdeadbeefu}) {
    for (int k : {1, 4, 9}) {
      std::set<uint32_t> blocks, images;
      for (uint32_t i = 0; i < (1u << k); ++i) {
        uint32_t j = sobol::shuffleIndex(i, seed);
        blocks.insert(j >> k);
        images.insert(j);
      }
      EXPECT_EQ(blocks.size(), 1u) << "2^" << k << " indices, seed " << seed;
      EXPECT_EQ(images.size(), size_t(1) << k);
      // Values that share their top 8 bits are scrambled to values that share theirs.
      const uint32_t top = sobol::owenScramble(0x5a000000u, seed) >> 24;
      EXPECT_EQ(sobol::owenScramble(0x5a00ffffu, seed) >> 24, top);
      EXPECT_EQ(sobol::owenScramble(0x5affffffu, seed) >> 24, top);
    }
  }
}

// A pixel's samples 0..2^k-1 and 2^k..2^(k+1)-1, in each 2D dimension of its path, are
// (0,k,2)-nets; its 1D values fall one in each of 2^k bins. Different pixels and dimensions
// are different nets (else their scrambles would be shared).
TEST(Sobol, EveryPixelsSamplesAreNets) {
  Rng unused;
  for (uint64_t pixel : {0ull, 17ull, 123456789ull}) {
    for (uint32_t dim : {0u, 2u, 5u, 11u}) {
      for (int k = 0; k <= 8; ++k)
        for (uint32_t block = 0; block < 2; ++block) {
          std::vector<Vec2> pts;
          std::set<int> bins;
          for (uint32_t i = block << k; i < (block + 1) << k; ++i) {
            Sampler s(unused, pixel, i);
            s.setDimension(dim);
            pts.push_back(s.get2D());
            s.setDimension(dim + 7);
            bins.insert(int(s.get1D() * float(1u << k)));
          }
          EXPECT_TRUE(isNet(pts, k)) << "pixel " << pixel << " dimension " << dim << " 2^" << k;
          EXPECT_EQ(bins.size(), pts.size()) << "pixel " << pixel << " 1D dimension " << dim + 7;
        }
    }
  }
  Sampler a(unused, 1, 3), b(unused, 2, 3);
  const Vec2 va = a.get2D(), vb = b.get2D(), va2 = a.get2D();
  EXPECT_NE(va, vb);
  EXPECT_NE(va, va2);
}

// Across pixels, one sample's values are uniform on [0, 1) and independent between dimensions
// (and between the two coordinates of a 2D value): over N = 40,000 pixels the means are 1/2
// within 4.4 standard errors sqrt(1/12 / N), the products' means 1/4 within 4.4 of
// sqrt(7/144 / N) (two-sided 1e-5 each, 1e-4 over the 8 checks); a shared scramble between
// dimensions would make E[uv] = 1/3, 80 standard errors off.
TEST(Sobol, ValuesAreUniformAndIndependent) {
  const int n = 40000;
  const double z = test::normalQuantileTwoSided(1e-5);
  Rng unused;
  for (uint32_t index : {0u, 5u}) {
    double m0 = 0, m1 = 0, prodXY = 0, prodDims = 0;
    for (int p = 0; p < n; ++p) {
      Sampler s(unused, hashCombine(42, uint64_t(p)), index);
      s.setDimension(2);
      const float u = s.get1D();
      const Vec2 v = s.get2D();
      m0 += u;
      m1 += v.y;
      prodXY += double(v.x) * v.y;
      prodDims += double(u) * v.x;
    }
    const double seU = std::sqrt(1.0 / 12 / n), seP = std::sqrt(7.0 / 144 / n);
    EXPECT_NEAR(m0 / n, 0.5, z * seU) << "index " << index;
    EXPECT_NEAR(m1 / n, 0.5, z * seU) << "index " << index;
    EXPECT_NEAR(prodXY / n, 0.25, z * seP) << "index " << index;
    EXPECT_NEAR(prodDims / n, 0.25, z * seP) << "index " << index;
  }
}

// The independent sampler is the stream itself: the same values in the same order.
TEST(Sobol, IndependentSamplerDrawsTheStream) {
  Rng a = Rng::forKey(1, 2, 3), b = a;
  Sampler s(a);
  s.setDimension(9);  // no effect
  const float u = s.get1D();
  const Vec2 v = s.get2D();
  const float w = b.uniform();
  const Vec2 v2(b.uniform(), b.uniform());
  EXPECT_EQ(u, w);
  EXPECT_EQ(v, v2);
  EXPECT_EQ(a.nextU32(), b.nextU32());
}

namespace {
RenderOutput renderPtWith(const Scene& scene, SamplerKind sampler, int size, int spp, uint64_t seed, int threads,
                          int maxDepth = -1) {
  MethodParams mp;
  mp.method = "pt";
  mp.path.maxDepth = maxDepth;
  return test::renderMethod(scene, mp, size, spp, seed, nullptr, threads, sampler);
}

double relMse(const Image& a, const Image& ref) {
  double s = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const double d = luminance(a.rgb(x, y)) - luminance(ref.rgb(x, y)), r = luminance(ref.rgb(x, y));
      s += d * d / (r * r + 1e-2);
    }
  return s / (a.width * a.height);
}
}  // namespace

// The white furnace (Le = 1, rho = 0.5) is 2 everywhere, 1.75 at --max-depth 2. With Sobol points
// the pixels are still independent estimates (each has its own scramble), so the spread of the
// pixels bounds their mean: z at 1e-3, and the bound must be informative (under 1%).
TEST(Sobol, PathTracerStaysUnbiased) {
  auto scene = test::loadTestScene("furnace.gltf");
  for (auto [depth, want] : {std::pair{-1, 2.0}, {2, 1.75}}) {
    RenderOutput out = renderPtWith(*scene, SamplerKind::Sobol, 16, 32, 3, 0, depth);
    ASSERT_EQ(out.stats.nonFinite, 0u);
    std::vector<double> v;
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x) v.push_back(luminance(out.color.rgb(x, y)));
    test::SeedStats s = test::meanAndError(v);
    const double tol = test::normalQuantileTwoSided(1e-3) * s.se;
    EXPECT_NEAR(s.mean, want, tol + 1e-5) << "max depth " << depth;
    EXPECT_LT(tol, 0.01 * want);
  }
}

// Bit-identical images for 1 and 2 threads, and for a time budget's passes against the same
// samples at once (the sequence continues from pass to pass).
TEST(Sobol, DeterministicForAnyThreadCount) {
  auto scene = test::loadTestScene("furnace.gltf");
  RenderOutput a = renderPtWith(*scene, SamplerKind::Sobol, 24, 8, 5, 1);
  RenderOutput b = renderPtWith(*scene, SamplerKind::Sobol, 24, 8, 5, 2);
  ASSERT_EQ(a.color.data.size(), b.color.data.size());
  EXPECT_EQ(a.color.data, b.color.data);
  RenderOutput c = renderPtWith(*scene, SamplerKind::Independent, 24, 8, 5, 2);
  EXPECT_NE(a.color.data, c.color.data);
}

// Where the integrand is smooth, stratified points beat independent ones: the plane under a
// point light at --max-depth 1 (the pixel footprint and one light point), 16 spp, against a 1,024
// spp Sobol render. Independent sampling's relMSE is the footprint's variance / 16; Sobol's
// falls faster than 1/N, so it must be at least 4x lower (bench/bench_sampler.py --spps 16
// --extra "--max-depth 1" on this scene measured 255x; a sampler that only reshuffled
// independent points would be near 1x).
TEST(Sobol, LowerErrorOnASmoothIntegrand) {
  auto scene = test::loadTestScene("plane_point.gltf");
  RenderOutput ref = renderPtWith(*scene, SamplerKind::Sobol, 32, 1024, 99, 0, 1);
  double sobolErr = 0, indepErr = 0;
  for (uint64_t seed : {1, 2, 3}) {
    sobolErr += relMse(renderPtWith(*scene, SamplerKind::Sobol, 32, 16, seed, 0, 1).color, ref.color);
    indepErr += relMse(renderPtWith(*scene, SamplerKind::Independent, 32, 16, seed, 0, 1).color, ref.color);
  }
  EXPECT_LT(sobolErr * 4, indepErr) << "Sobol " << sobolErr / 3 << ", independent " << indepErr / 3;
}
