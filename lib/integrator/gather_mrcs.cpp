#include "integrator/gather_mrcs.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <queue>

#include "core/interrupt.h"
#include "core/progress.h"
#include "integrator/methods.h"

namespace vslcuts {

namespace {

double gaussian(Rng& rng) {  // Box-Muller
  double u1 = 1.0 - rng.uniformDouble(), u2 = rng.uniformDouble();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
}

struct Columns {
  const std::vector<float>& m;
  size_t rows;
  std::vector<double> norm;
  const float* col(uint32_t j) const { return m.data() + size_t(j) * rows; }
};

// cost(C) = (sum |r_i|)^2 - |sum r_i|^2: half the paper's pairwise sum
// sum_{i,j} |r_i||r_j| |r_i/|r_i| - r_j/|r_j||^2, expanded with |r/|r|| = 1. Clamped at 0 against
// rounding.
double clusterCost(const Columns& c, const std::vector<uint32_t>& members) {
  double s = 0;
  std::vector<double> sum(c.rows, 0.0);
  for (uint32_t j : members) {
    s += c.norm[j];
    const float* v = c.col(j);
    for (size_t r = 0; r < c.rows; ++r) sum[r] += v[r];
  }
  double n2 = 0;
  for (double v : sum) n2 += v * v;
  return std::max(0.0, s * s - n2);
}

// Splits `members` in two along a random projection of the normalised columns, at the point
// that minimises the sum of the two costs (prefix sums of norms and columns). False when every
// split leaves a side empty.
bool splitCluster(const Columns& c, const std::vector<uint32_t>& members, Rng& rng, std::vector<uint32_t>& a,
                  std::vector<uint32_t>& b) {
  size_t n = members.size(), R = c.rows;
  if (n < 2) return false;
  std::vector<double> dir(R);
  for (double& d : dir) d = gaussian(rng);
  std::vector<std::pair<double, uint32_t>> proj(n);
  for (size_t k = 0; k < n; ++k) {
    const float* v = c.col(members[k]);
    double d = 0;
    for (size_t r = 0; r < R; ++r) d += double(v[r]) * dir[r];
    proj[k] = {d / c.norm[members[k]], members[k]};
  }
  std::sort(proj.begin(), proj.end());
  // Totals, then left prefixes: |L|^2 and T.L updated per step, |T - L|^2 = |T|^2 - 2 T.L + |L|^2.
  std::vector<double> T(R, 0.0), L(R, 0.0);
  double sT = 0;
  for (auto& pr : proj) {
    sT += c.norm[pr.second];
    const float* v = c.col(pr.second);
    for (size_t r = 0; r < R; ++r) T[r] += v[r];
  }
  double T2 = 0;
  for (double t : T) T2 += t * t;
  double sL = 0, L2 = 0, TL = 0, best = INFINITY;
  size_t bestK = 0;
  for (size_t k = 0; k + 1 < n; ++k) {
    const float* v = c.col(proj[k].second);
    double Lv = 0, Tv = 0, v2 = 0;
    for (size_t r = 0; r < R; ++r) {
      Lv += L[r] * v[r];
      Tv += T[r] * v[r];
      v2 += double(v[r]) * v[r];
      L[r] += v[r];
    }
    L2 += 2 * Lv + v2;
    TL += Tv;
    sL += c.norm[proj[k].second];
    double sR = sT - sL, R2 = T2 - 2 * TL + L2;
    double cost = std::max(0.0, sL * sL - L2) + std::max(0.0, sR * sR - R2);
    if (cost < best) best = cost, bestK = k + 1;
  }
  if (bestK == 0) return false;
  a.clear(), b.clear();
  for (size_t k = 0; k < n; ++k) (k < bestK ? a : b).push_back(proj[k].second);
  return true;
}

}  // namespace

namespace {

// The columns that light no row, in k clusters: runs of equal power along a Morton order of
// their positions, each with a representative drawn in proportion to power and weighted by the
// run's power over its own. Unbiased over the choice for every pixel, as the seen clusters are:
// a light that misses the rows of one iteration is still rendered with its share.
void clusterUnseen(const std::vector<uint32_t>& zero, size_t k, const std::vector<Vec3>& position,
                   const std::vector<double>& power, uint64_t seed, MrcsClustering& out) {
  if (zero.empty() || k == 0) return;
  Vec3 lo(INFINITY), hi(-INFINITY);
  for (uint32_t j : zero) lo = glm::min(lo, position[j]), hi = glm::max(hi, position[j]);
  std::vector<std::pair<uint32_t, uint32_t>> order;
  order.reserve(zero.size());
  double total = 0;
  for (uint32_t j : zero) {
    order.push_back({mortonCode(position[j], lo, hi - lo), j});
    total += power[j];
  }
  std::sort(order.begin(), order.end());
  if (!(total > 0)) return;  // no power: they light nothing
  k = std::min(k, order.size());
  size_t next = 0;
  double acc = 0;  // power of the runs so far
  for (size_t c = 0; c < k && next < order.size(); ++c) {
    // Members up to the (c + 1)/k quantile of the power (the last run takes the rest).
    MrcsClustering::LightCluster cl;
    cl.unseen = true;
    const double target = total * double(c + 1) / double(k);
    double sum = 0;
    while (next < order.size() && (cl.members.empty() || c + 1 == k || acc + sum < target)) {
      cl.members.push_back(order[next].second);
      sum += power[order[next].second];
      ++next;
    }
    acc += sum;
    if (!(sum > 0)) continue;  // a run of black lights
    Rng pick = Rng::forKey(seed, 0x6d7263737aULL, c);
    double u = pick.uniformDouble() * sum, run = 0;
    cl.representative = cl.members.back();
    for (uint32_t j : cl.members) {
      if (!(power[j] > 0)) continue;
      cl.representative = j;  // the last powered member, should rounding leave u at the end
      if ((run += power[j]) > u) break;
    }
    cl.weight = cl.members.size() == 1 ? 1.0 : sum / power[cl.representative];
    out.clusters.push_back(std::move(cl));
    ++out.unseenClusters;
  }
}

}  // namespace

MrcsClustering mrcsCluster(const std::vector<float>& columns, size_t rows, size_t clusters, uint64_t seed,
                           const std::vector<Vec3>& position, const std::vector<double>& power) {
  MrcsClustering out;
  size_t m = rows > 0 ? columns.size() / rows : 0;
  if (m == 0) return out;
  clusters = std::max<size_t>(clusters, 1);
  if (clusters >= m) {  // every light alone: brute force
    out.clusters.resize(m);
    for (size_t j = 0; j < m; ++j)
      out.clusters[j].members = {uint32_t(j)}, out.clusters[j].representative = uint32_t(j);
    return out;
  }
  Columns c{columns, rows, std::vector<double>(m, 0.0)};
  std::vector<uint32_t> nonzero, zero;
  double zeroPower = 0, totalPower = 0;
  for (size_t j = 0; j < m; ++j) {
    const float* v = c.col(uint32_t(j));
    double n2 = 0;
    for (size_t r = 0; r < rows; ++r) n2 += double(v[r]) * v[r];
    c.norm[j] = std::sqrt(n2);
    bool seen = c.norm[j] > 0 && std::isfinite(c.norm[j]);
    (seen ? nonzero : zero).push_back(uint32_t(j));
    totalPower += power[j];
    if (!seen) zeroPower += power[j];
  }
  out.zeroColumns = zero.size();
  // The budget: the unseen lights light little of the image, since no row saw them: a region
  // that is a share q of the image escapes all R jittered rows with probability (1 - q)^R, 5%
  // at q = 3/R. So they get clusters in proportion to their share of the power times 3/R (at
  // least one when they have any, and what the seen ones cannot use; a single cluster stays
  // with the seen lights; docs/benchmarks/gatherers_mrcs.md compares it with the power alone).
  size_t unseenBudget = 0;
  if (!zero.empty() && zeroPower > 0) {
    if (nonzero.empty()) {
      unseenBudget = clusters;
    } else if (clusters >= 2) {
      const double imageShare = std::min(1.0, 3.0 / double(rows));
      unseenBudget = std::clamp<size_t>(size_t(std::lround(imageShare * double(clusters) * zeroPower / totalPower)), 1,
                                        clusters - 1);
      unseenBudget = std::max(unseenBudget, clusters - std::min(clusters - unseenBudget, nonzero.size()));
    }
  }
  const size_t seenBudget = clusters - std::min(clusters, unseenBudget);
  if (nonzero.empty() || seenBudget == 0) {
    clusterUnseen(zero, unseenBudget, position, power, seed, out);
    return out;
  }
  clusters = seenBudget;

  Rng rng = Rng::forKey(seed, 0x6d72637363ULL);
  std::vector<std::vector<uint32_t>> groups;
  if (clusters >= nonzero.size()) {
    for (uint32_t j : nonzero) groups.push_back({j});
  } else {
    // Sampling clustering: about 2/3 of the clusters from centres drawn in proportion to the
    // norm; a column joins the centre c minimising |r_c| (1 - rhat_i . rhat_c), the cost it adds
    // (the paper's distance up to the column's own norm), with the dot products taken in a
    // random projection to D dimensions (Johnson-Lindenstrauss: error ~ 1/sqrt(D)).
    size_t c0 = std::max<size_t>(1, clusters * 2 / 3);
    std::vector<double> cdf(nonzero.size());
    double acc = 0;
    for (size_t k = 0; k < nonzero.size(); ++k) cdf[k] = (acc += c.norm[nonzero[k]]);
    std::vector<uint32_t> centres;
    for (size_t k = 0; k < c0; ++k) {
      double u = rng.uniformDouble() * acc;
      size_t i =
          std::min<size_t>(size_t(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin()), nonzero.size() - 1);
      centres.push_back(nonzero[i]);
    }
    std::sort(centres.begin(), centres.end());
    centres.erase(std::unique(centres.begin(), centres.end()), centres.end());
    const size_t D = std::min<size_t>(rows, 32);
    std::vector<double> P(rows * D);
    for (double& p : P) p = gaussian(rng) / std::sqrt(double(D));
    std::vector<float> proj(m * D, 0.0f);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nonzero.size(), 256), [&](const tbb::blocked_range<size_t>& rg) {
      for (size_t k = rg.begin(); k < rg.end(); ++k) {
        uint32_t j = nonzero[k];
        const float* v = c.col(j);
        for (size_t d = 0; d < D; ++d) {
          double s = 0;
          for (size_t r = 0; r < rows; ++r) s += double(v[r]) * P[r * D + d];
          proj[size_t(j) * D + d] = float(s / c.norm[j]);
        }
      }
    });
    std::vector<uint32_t> assign(m, 0);
    std::vector<int32_t> centreOf(m, -1);
    for (size_t k = 0; k < centres.size(); ++k) centreOf[centres[k]] = int32_t(k);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nonzero.size(), 256), [&](const tbb::blocked_range<size_t>& rg) {
      for (size_t k = rg.begin(); k < rg.end(); ++k) {
        uint32_t j = nonzero[k];
        if (centreOf[j] >= 0) {
          assign[j] = uint32_t(centreOf[j]);
          continue;
        }
        double best = INFINITY;
        uint32_t bi = 0;
        for (size_t q = 0; q < centres.size(); ++q) {
          const float* a = &proj[size_t(j) * D];
          const float* b = &proj[size_t(centres[q]) * D];
          double dot = 0;
          for (size_t d = 0; d < D; ++d) dot += double(a[d]) * b[d];
          double cost = c.norm[centres[q]] * (1.0 - dot);
          if (cost < best) best = cost, bi = uint32_t(q);
        }
        assign[j] = bi;
      }
    });
    groups.assign(centres.size(), {});
    for (uint32_t j : nonzero) groups[assign[j]].push_back(j);
    groups.erase(std::remove_if(groups.begin(), groups.end(), [](const auto& g) { return g.empty(); }), groups.end());
  }

  // Top-down splitting of the costliest cluster until there are `clusters`.
  std::vector<double> cost(groups.size());
  std::priority_queue<std::pair<double, size_t>> heap;
  for (size_t g = 0; g < groups.size(); ++g) heap.push({cost[g] = clusterCost(c, groups[g]), g});
  std::vector<uint32_t> a, b;
  while (groups.size() < clusters && !heap.empty()) {
    auto [cst, g] = heap.top();
    heap.pop();
    if (!(cst > 0) || !splitCluster(c, groups[g], rng, a, b)) continue;  // cannot improve: leave it
    groups[g] = a;
    groups.push_back(b);
    heap.push({cost[g] = clusterCost(c, groups[g]), g});
    cost.push_back(clusterCost(c, groups.back()));
    heap.push({cost.back(), groups.size() - 1});
  }

  // One representative per cluster in proportion to its norm, weighted by total / its own.
  for (size_t g = 0; g < groups.size(); ++g) {
    MrcsClustering::LightCluster cl;
    cl.members = std::move(groups[g]);
    cl.cost = cost[g];
    if (cl.members.size() == 1) {
      cl.representative = cl.members[0];
    } else {
      double total = 0;
      for (uint32_t j : cl.members) total += c.norm[j];
      Rng pick = Rng::forKey(seed, 0x6d72637370ULL, g);
      double u = pick.uniformDouble() * total, run = 0;
      cl.representative = cl.members.back();
      for (uint32_t j : cl.members)
        if ((run += c.norm[j]) > u) {
          cl.representative = j;
          break;
        }
      cl.weight = total / c.norm[cl.representative];
    }
    out.clusters.push_back(std::move(cl));
  }
  clusterUnseen(zero, unseenBudget, position, power, seed, out);
  return out;
}

namespace {

class MrcsGatherer : public Gatherer {
 public:
  explicit MrcsGatherer(const MrcsParams& p) : p_(p) {}
  const char* name() const override { return "mrcs"; }
  bool needsDepthFilter() const override { return true; }

  void prepare(const GatherContext& ctx, std::vector<VirtualLight>& /*lights*/, nlohmann::json& stats) override {
    const Scene& scene = *ctx.scene;
    const size_t m = ctx.lights->size();
    int w = ctx.width, h = ctx.height;
    if (w <= 0 || h <= 0) {
      float aspect = scene.camera.aspectRatio > 0 ? scene.camera.aspectRatio : 1.0f;
      w = aspect >= 1 ? 512 : std::max(1, int(std::lround(512 * aspect)));
      h = aspect >= 1 ? std::max(1, int(std::lround(512 / aspect))) : 512;
    }
    const size_t R = size_t(std::max(1, p_.rows));
    const uint64_t seed = hashCombine(ctx.seed, p_.seed);
    // Rows: stratified over the cells of an nx x ny grid that covers the image (C = nx ny >= R
    // cells of equal area): row r is a uniform point of the cells [r C / R, (r + 1) C / R) in
    // scanline order, so every point of the image is equally likely to be some row's (the rows'
    // sums estimate the image's). Taking the first R cells instead left the grid's last cells
    // out: on the glossy room at 32x32 the rows then saw 3-5% less light than the image.
    const int nx = std::max(1, int(std::lround(std::sqrt(double(R) * w / h))));
    const int ny = std::max(1, int((R + size_t(nx) - 1) / size_t(nx)));
    const double cellsPerRow = double(nx) * ny / double(R);
    // The camera ray of row r, its jitter from the stream `key`.
    auto rowRay = [&](size_t r, uint64_t key) {
      Rng rng = Rng::forKey(seed, key, r);
      size_t cell = std::min(size_t(nx) * ny - 1, size_t((double(r) + rng.uniformDouble()) * cellsPerRow));
      int cx = int(cell % size_t(nx)), cy = int(cell / size_t(nx));
      float px = (cx + rng.uniform()) * float(w) / float(nx), py = (cy + rng.uniform()) * float(h) / float(ny);
      return scene.camera.generateRay(std::min(px, w - 1e-3f), std::min(py, h - 1e-3f), w, h);
    };
    // Column-major (a light's R values together, as the clustering reads them); each row is
    // summed in a buffer of its own and then scattered, so the matrix is never held twice.
    std::vector<float> columns(R * m, 0.0f);
    auto t0 = std::chrono::steady_clock::now();
    RayCounters rowCounters;
    {
      Progress prog("mrcs rows", R, ctx.quiet);
      tbb::task_arena arena(ctx.threads > 0 ? ctx.threads : tbb::task_arena::automatic);
      tbb::enumerable_thread_specific<RayCounters> counters;
      arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, R, 1), [&](const tbb::blocked_range<size_t>& rg) {
          std::vector<ShadingPoint> pts;
          std::vector<float> row(m);
          RayCounters& rc = counters.local();
          for (size_t r = rg.begin(); r < rg.end(); ++r) {
            if (interruptRequested()) return;
            pts.clear();
            ctx.cameraPoints(rowRay(r, 0x6d72637372ULL), rc, pts);
            std::fill(row.begin(), row.end(), 0.0f);
            for (const ShadingPoint& x : pts)
              for (size_t j = 0; j < m; ++j) {
                float v = luminance(x.beta * ctx.pair(uint32_t(j), x, rc));
                row[j] += std::isfinite(v) ? v : 0.0f;
              }
            for (size_t j = 0; j < m; ++j) columns[j * R + r] = row[j];
            prog.add(1);
          }
        });
      });
      for (const RayCounters& c : counters) rowCounters += c;
    }
    checkInterrupt("the MRCS rows");
    double tRows = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    t0 = std::chrono::steady_clock::now();
    std::vector<Vec3> position(m);
    std::vector<double> power(m);
    for (size_t j = 0; j < m; ++j) {
      position[j] = (*ctx.lights)[j].p;
      float f = luminance((*ctx.lights)[j].flux);
      power[j] = std::isfinite(f) && f > 0 ? f : 0.0;
    }
    MrcsClustering cl = mrcsCluster(columns, R, size_t(std::max(1, p_.clusters)), seed, position, power);
    double tCluster = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // The share of the lights' flux that the rows never saw.
    double zeroFlux = 0, flux = 0;
    for (size_t j = 0; j < m; ++j) {
      flux += power[j];
      const float* v = &columns[j * R];
      if (std::all_of(v, v + R, [](float x) { return x == 0.0f; })) zeroFlux += power[j];
    }
    // The near field (see gather()): per cluster of two or more lights, the members' centroid and
    // spread weighted as the representative's choice is (the reduced norms, for an unseen cluster
    // the power), the radius within which a member is evaluated itself, and a bound on the
    // members' distance from the centroid for the quick test.
    clusters_.clear();
    repLights_.clear();
    members_.clear();
    memberPos_.clear();
    const std::vector<VirtualLight>& L = *ctx.lights;
    size_t withNear = 0;
    double nearRadiusSum = 0;
    for (const auto& c : cl.clusters) {
      Cluster k;
      k.rep = c.representative;
      k.weight = c.weight;
      if (c.members.size() >= 2 && p_.nearField > 0) {
        glm::dvec3 centroid(0);
        double wsum = 0;
        std::vector<double> wj(c.members.size());
        for (size_t q = 0; q < c.members.size(); ++q) {
          const uint32_t j = c.members[q];
          double n = 0;
          if (c.unseen) {
            n = power[j];
          } else {
            for (size_t r = 0; r < R; ++r) n += double(columns[size_t(j) * R + r]) * columns[size_t(j) * R + r];
            n = std::sqrt(n);
          }
          wj[q] = n;
          wsum += n;
          centroid += n * glm::dvec3(L[j].p);
        }
        if (wsum > 0) {
          centroid /= wsum;
          double spread2 = 0, reach = 0;
          for (size_t q = 0; q < c.members.size(); ++q) {
            glm::dvec3 d = glm::dvec3(L[c.members[q]].p) - centroid;
            spread2 += wj[q] * glm::dot(d, d);
            reach = std::max(reach, glm::length(d));
          }
          const double spread = std::sqrt(spread2 / wsum);
          const double near = p_.nearField * spread;
          // A VSL representative stands, beyond the near radius, for lights spread over the
          // cluster: with its own sphere it would put the cluster's flux into a highlight of one
          // light's size on a glossy receiver. Its sphere gets the spread, added in quadrature to
          // its own radius and shrunk with the progressive iteration's radii, so that the blur's
          // bias falls with them as the own spheres' does. Only points beyond the near radius
          // see it, under a cone of half-angle at most about asin(shrink / near_field): the
          // light a grown sphere loses below a receiver's horizon (which nothing puts
          // back where it belongs) is confined to the first iterations' edge of the near field.
          if (L[c.representative].radius > 0 && p_.clusterSpheres) {  // a sphere (not a VPL)
            VirtualLight v = L[c.representative];
            const double g = p_.sphereShrink * spread;
            v.radius = float(std::sqrt(double(v.radius) * v.radius + g * g));
            k.own = int32_t(repLights_.size());
            repLights_.push_back(v);
          }
          if (near > 0) {
            k.centroid = Vec3(centroid);
            k.near2 = float(near * near);
            // Every member lies within `reach` of the centroid, so a point farther than reach +
            // near from it has no member within `near` (the margin covers float rounding).
            const double outer = (reach + near) * 1.0001 + 1e-6 * (glm::length(centroid) + reach);
            k.outer2 = float(outer * outer);
            k.first = uint32_t(members_.size());
            for (uint32_t j : c.members) members_.push_back(j), memberPos_.push_back(L[j].p);
            k.count = uint32_t(c.members.size());
            ++withNear;
            nearRadiusSum += near;
          }
        }
      }
      clusters_.push_back(k);
    }
    stats["mrcs"] = {{"rows", R},
                     {"clusters_requested", p_.clusters},
                     {"clusters", clusters_.size()},
                     {"zero_columns", cl.zeroColumns},
                     {"zero_column_clusters", cl.unseenClusters},
                     {"zero_column_flux_share", flux > 0 && clusters_.size() < m ? zeroFlux / flux : 0.0},
                     {"row_pairs", rowCounters.sum[ctx.pairSlot]},
                     {"time_rows", tRows},
                     {"time_clustering", tCluster},
                     {"matrix_bytes", R * m * sizeof(float)},
                     {"near_field", p_.nearField},
                     {"clusters_with_near_field", withNear},
                     {"near_field_radius_mean", withNear ? nearRadiusSum / double(withNear) : 0.0}};
    if (m > 0 && cl.zeroColumns == m && clusters_.size() < m)
      stats["warnings"].push_back("mrcs: all " + std::to_string(m) +
                                  " reduced columns are zero (no virtual light reaches the " + std::to_string(R) +
                                  " sampled pixels): the clusters follow position and power alone");
  }

  // Per cluster: the members within the near radius of x are evaluated themselves (weight 1),
  // and the representative, when it is not one of them, stands for the rest with its weight.
  // Over the representative's choice (probability p_j, weight 1 / p_j) the expectation is
  // sum_{near} f_j + sum_j p_j [j far] f_j / p_j = sum_j f_j: unbiased for every point. Far from
  // x the members' light differs from the representative's by its direction and distance only,
  // so a diffuse receiver's pair from the representative is bounded by about the cluster's flux
  // over the near radius squared, not over its own sphere's radius squared. The near radius
  // follows the cluster's spread, which does not shrink with the light count. (The error against
  // brute force at a fixed cluster count still rises from 10^4 to 10^5 lights on some scenes,
  // 1.3-2.4x, docs/benchmarks/gatherers_mrcs.md; the cause is not found.)
  Spectrum gather(const GatherContext& ctx, const ShadingPoint& x, Rng& rng, RayCounters& c, float*) const override {
    glm::dvec3 sum(0);
    const Vec3 p = x.si.p;
    auto dist2 = [&](const Vec3& y) {
      Vec3 d = y - p;
      return glm::dot(d, d);
    };
    for (const Cluster& k : clusters_) {
      auto repPair = [&] { return k.own >= 0 ? ctx.pairWith(repLights_[size_t(k.own)], x, c) : ctx.pair(k.rep, x, c); };
      if (k.count == 0 || !(dist2(k.centroid) < k.outer2)) {
        sum += glm::dvec3(repPair()) * k.weight;
        continue;
      }
      bool repNear = false;
      for (uint32_t q = k.first; q < k.first + k.count; ++q)
        if (dist2(memberPos_[q]) < k.near2) {
          sum += glm::dvec3(ctx.pair(members_[q], x, c));
          repNear |= members_[q] == k.rep;
        }
      if (!repNear) sum += glm::dvec3(repPair()) * k.weight;
    }
    return Spectrum(sum);
  }

 private:
  struct Cluster {
    uint32_t rep = 0;
    double weight = 1;
    // Near field (count > 0): members_[first, first + count), their centroid, the squared near
    // radius and the squared distance from the centroid beyond which no member is near.
    uint32_t first = 0, count = 0;
    Vec3 centroid{0};
    float near2 = 0, outer2 = 0;
    int32_t own = -1;  // >= 0: the representative with the cluster's sphere, repLights_[own]
  };
  MrcsParams p_;
  std::vector<Cluster> clusters_;
  std::vector<VirtualLight> repLights_;
  std::vector<uint32_t> members_;
  std::vector<Vec3> memberPos_;
};

}  // namespace

std::unique_ptr<Gatherer> makeMrcsGatherer(const MrcsParams& p) { return std::make_unique<MrcsGatherer>(p); }

// Its registry row (methods.cpp lists it in gatherers()); its options read p.many.mrcs.
const GathererInfo& mrcsGatherer() {
  static const GathererInfo row{
      "mrcs",
      "mrcs",
      "{noun} with matrix row-column sampling (Hasan et al. 2007, 2009; one clustering per light set)",
      {integerOption(
           "--rows", [](MethodParams& p) -> int& { return p.many.mrcs.rows; }, 1, 1 << 20,
           "mrcs: sampled pixels (rows of the reduced matrix)")
           .swept({"300"}, "r"),
       integerOption(
           "--clusters", [](MethodParams& p) -> int& { return p.many.mrcs.clusters; }, 1, 1 << 30,
           "mrcs: light clusters (lights evaluated per shading point)")
           .swept({"300", "1000"}, "c"),
       realOption(
           "--near-field", [](MethodParams& p) -> float& { return p.many.mrcs.nearField; }, 0, 1e6,
           "mrcs: a cluster's members within this many times its spread of a shading point are evaluated "
           "themselves, the representative stands for the rest (unbiased; 0: the representative alone)"),
       booleanOption(
           "--cluster-spheres", [](MethodParams& p) -> bool& { return p.many.mrcs.clusterSpheres; },
           "vsl-mrcs: beyond the near field a representative's sphere grows by its cluster's spread, shrunk "
           "with progressive radii (true), or keeps its own k-NN sphere (false; always without a near "
           "field)")},
      false,
      [](const MethodParams& p) {
        MrcsParams m = p.many.mrcs;
        m.sphereShrink = p.radius.shrink;
        return makeMrcsGatherer(m);
      },
      // The reduced matrix (a float per row and light), its column norms and projections, the
      // near field's member list and positions.
      [](const MethodParams& p) {
        double rows = std::max(1, p.many.mrcs.rows);
        return 4 * rows + 4 * std::min(rows, 32.0) + 56;
      }};
  return row;
}

}  // namespace vslcuts
