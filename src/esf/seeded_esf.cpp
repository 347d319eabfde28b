// PCL's Ensemble of Shape Functions (Wohlkinger and Vincze, 2011) with an explicit seed.
//
// This follows PCL 1.13's pcl::ESFEstimation (pcl/features/impl/esf.hpp, BSD-3-Clause,
// Copyright (c) 2010-2011 Willow Garage, Inc., (c) 2012- Open Perception, Inc.) step by step and
// with the same floating-point operations, so that a given seed reproduces stock PCL after
// srand(seed) bit for bit. What differs is only what stock PCL gets wrong:
//   * the random triples come from a GlibcRandom owned by the call, not from the global rand()
//     reseeded from the wall clock, so results are reproducible and calls are thread-safe;
//   * voxel lookups outside the 64^3 grid (possible when rounding puts a point a hair beyond the
//     unit sphere) read as empty instead of reading out of bounds;
//   * a cloud on which no valid triple can be found raises DegenerateCloud instead of looping
//     forever;
//   * the k-d tree that pcl::Feature::initCompute builds (and ESF never uses) is not built.
// The centring and scaling use PCL's own functions, so they are literally PCL's arithmetic.

#include "seeded_esf.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <pcl/common/centroid.h>
#include <pcl/common/distances.h>
#include <pcl/common/transforms.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "glibc_random.hpp"

namespace toolsub {
namespace {

constexpr int kGrid = 64;        // voxel grid edge (PCL's GRIDSIZE)
constexpr int kHalfGrid = 32;    // PCL's GRIDSIZE_H: the cloud is scaled into a sphere of radius 32
constexpr int kBins = 64;        // bins per histogram; 10 histograms make the 640 values
constexpr std::size_t kSamples = 20000;  // point triples drawn
// Rejected draws allowed before a cloud is declared degenerate. An ordinary cloud needs a few
// percent more draws than samples; 1000x means the cloud has (almost) no valid triangle.
constexpr std::size_t kMaxDraws = 1000 * kSamples;

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

inline float pcl_round_f(float x) {  // PCL's pcl_round(float)
  return x < 0.0f ? std::ceil(x - 0.5f) : std::floor(x + 0.5f);
}

// Voxel index of a coordinate, as PCL computes it for points already scaled into the grid.
inline int voxel_index(float c) {
  return c < 0.0 ? static_cast<int>(std::floor(c) + kHalfGrid)
                 : static_cast<int>(std::ceil(c) + kHalfGrid - 1);
}

// The occupancy grid, with a margin of one empty voxel on every side. Points scaled into the
// sphere of radius 32 have voxel indices in [0, 63], except that rounding can put one a hair
// outside, at -1 or 64; lines between such voxels stay inside [-1, 64]. The margin makes those
// lookups read "empty" without a bounds check (stock PCL reads out of bounds there).
class VoxelGrid {
 public:
  static constexpr int kSide = kGrid + 2;
  static constexpr std::ptrdiff_t kStride[3] = {kSide * kSide, kSide, 1};

  VoxelGrid() : cells_(static_cast<std::size_t>(kSide) * kSide * kSide, 0) {}

  // PCL's voxelize9: mark each point's voxel and its 26 neighbours as occupied (inside the
  // 64^3 grid only, as PCL does).
  void mark(const Cloud& cloud) {
    for (const auto& p : cloud) {
      const int xx = voxel_index(p.x), yy = voxel_index(p.y), zz = voxel_index(p.z);
      for (int x = std::max(xx - 1, 0); x <= std::min(xx + 1, kGrid - 1); ++x)
        for (int y = std::max(yy - 1, 0); y <= std::min(yy + 1, kGrid - 1); ++y)
          for (int z = std::max(zz - 1, 0); z <= std::min(zz + 1, kGrid - 1); ++z)
            cells_[offset(x, y, z)] = 1;
    }
  }

  // Linear offset of voxel (x, y, z), for x, y, z in [-1, 64].
  static std::ptrdiff_t offset(int x, int y, int z) {
    return (x + 1) * kStride[0] + (y + 1) * kStride[1] + (z + 1);
  }
  int occupied(std::ptrdiff_t offset) const { return cells_[offset]; }

 private:
  std::vector<unsigned char> cells_;
};

// One branch of PCL's lci: a 3-D Bresenham walk that steps along the dominant axis `Major` and
// along `A` and `B` (in the order PCL updates them) when their error terms say so. Counts the
// voxels visited (all but the last) and how many of them are occupied.
template <int Major, int A, int B>
void bresenham(const VoxelGrid& grid, std::ptrdiff_t& at, int steps, const int inc[3],
               const int twice[3], int& voxelcount, int& voxel_in) {
  int err_1 = twice[A] - steps;
  int err_2 = twice[B] - steps;
  const std::ptrdiff_t step_a = inc[A] * VoxelGrid::kStride[A];
  const std::ptrdiff_t step_b = inc[B] * VoxelGrid::kStride[B];
  const std::ptrdiff_t step_major = inc[Major] * VoxelGrid::kStride[Major];
  // Which way each step goes depends on the data and is hard to predict: the updates are
  // selects rather than branches (the same integer arithmetic as PCL's ifs).
  const int twice_major = twice[Major];
  for (int i = 1; i < steps; ++i) {
    voxel_in += grid.occupied(at);
    const bool move_a = err_1 > 0, move_b = err_2 > 0;
    at += (move_a ? step_a : 0) + (move_b ? step_b : 0) + step_major;
    err_1 += twice[A] - (move_a ? twice_major : 0);
    err_2 += twice[B] - (move_b ? twice_major : 0);
  }
  if (steps > 1) voxelcount += steps - 1;
}

// PCL's lci: walk the voxels on the line between two voxels and classify the line as inside
// the shape (0), outside (1) or mixed (2, with the inside ratio).
int line_class(const VoxelGrid& grid, int x1, int y1, int z1, int x2, int y2, int z2,
               float& ratio, int& incnt, int& pointcount) {
  int voxelcount = 0;
  int voxel_in = 0;
  const int d[3] = {x2 - x1, y2 - y1, z2 - z1};
  const int inc[3] = {d[0] < 0 ? -1 : 1, d[1] < 0 ? -1 : 1, d[2] < 0 ? -1 : 1};
  const int l = std::abs(d[0]), m = std::abs(d[1]), n = std::abs(d[2]);
  const int twice[3] = {2 * l, 2 * m, 2 * n};
  std::ptrdiff_t at = VoxelGrid::offset(x1, y1, z1);
  if ((l >= m) & (l >= n))
    bresenham<0, 1, 2>(grid, at, l, inc, twice, voxelcount, voxel_in);
  else if ((m >= l) & (m >= n))
    bresenham<1, 0, 2>(grid, at, m, inc, twice, voxelcount, voxel_in);
  else
    bresenham<2, 1, 0>(grid, at, n, inc, twice, voxelcount, voxel_in);
  ++voxelcount;
  voxel_in += grid.occupied(at);
  incnt = voxel_in;
  pointcount = voxelcount;
  if (voxel_in >= voxelcount - 1) return 0;
  if (voxel_in <= 7) return 1;
  ratio = static_cast<float>(voxel_in) / static_cast<float>(voxelcount);
  return 2;
}

// PCL's scale_points_unit_sphere: centre the cloud and scale it into a sphere of radius 32.
Cloud scaled_to_grid(const Cloud& cloud) {
  Eigen::Vector4f centroid;
  pcl::compute3DCentroid(cloud, centroid);
  Cloud local;
  pcl::demeanPointCloud(cloud, centroid, local);
  float max_distance = 0;
  const pcl::PointXYZ cog(0, 0, 0);
  for (const auto& point : local) {
    const float d = pcl::euclideanDistance(cog, point);
    if (d > max_distance) max_distance = d;
  }
  if (!(max_distance > 0.0f) || !std::isfinite(max_distance) || !centroid.allFinite())
    throw DegenerateCloud(max_distance == 0.0f
                              ? "all points coincide"
                              : "coordinates too large to centre and scale in float precision");
  const float scale_factor = 1.0f / max_distance * static_cast<float>(kHalfGrid);
  Eigen::Affine3f matrix = Eigen::Affine3f::Identity();
  matrix.scale(scale_factor);
  pcl::transformPointCloud(local, local, matrix);
  return local;
}

inline void voxel_of(const Eigen::Vector4f& p, int out[3]) {
  out[0] = voxel_index(p[0]);
  out[1] = voxel_index(p[1]);
  out[2] = voxel_index(p[2]);
}

// PCL's computeESF on a cloud already scaled into the grid.
EsfHistogram compute(const Cloud& pc, const VoxelGrid& grid, GlibcRandom& random) {
  const auto maxindex = static_cast<std::uint32_t>(pc.size());
  std::vector<float> d2v, d3v, wt_d3;
  std::vector<int> wt_d2;
  d2v.reserve(kSamples * 3);
  d3v.reserve(kSamples);
  wt_d2.reserve(kSamples * 3);
  wt_d3.reserve(kSamples);

  float h_in[kBins] = {0}, h_out[kBins] = {0}, h_mix[kBins] = {0}, h_mix_ratio[kBins] = {0};
  float h_a3_in[kBins] = {0}, h_a3_out[kBins] = {0}, h_a3_mix[kBins] = {0};
  float h_d3_in[kBins] = {0}, h_d3_out[kBins] = {0}, h_d3_mix[kBins] = {0};

  float ratio = 0.0;
  const float pih = static_cast<float>(M_PI) / 2.0f;
  std::size_t draws = 0;
  for (std::size_t accepted = 0; accepted < kSamples;) {
    if (++draws > kMaxDraws)
      throw DegenerateCloud("no valid point triple in " + std::to_string(kMaxDraws) +
                            " draws: the points lie (almost) on a line or in a few spots");
    // rand() % size, as PCL draws; 32-bit division gives the same result, faster.
    const int index1 = static_cast<int>(static_cast<std::uint32_t>(random.next()) % maxindex);
    const int index2 = static_cast<int>(static_cast<std::uint32_t>(random.next()) % maxindex);
    const int index3 = static_cast<int>(static_cast<std::uint32_t>(random.next()) % maxindex);
    if (index1 == index2 || index1 == index3 || index2 == index3) continue;

    const Eigen::Vector4f p1 = pc[index1].getVector4fMap();
    const Eigen::Vector4f p2 = pc[index2].getVector4fMap();
    const Eigen::Vector4f p3 = pc[index3].getVector4fMap();

    // A3: the angles of the triangle.
    Eigen::Vector4f v21(p2 - p1);
    Eigen::Vector4f v31(p3 - p1);
    Eigen::Vector4f v23(p2 - p3);
    const float a = v21.norm(), b = v31.norm(), c = v23.norm(), s = (a + b + c) * 0.5f;
    if (s * (s - a) * (s - b) * (s - c) <= 0.001f) continue;
    v21.normalize();
    v31.normalize();
    v23.normalize();
    const float t1 = pcl_round_f(std::acos(std::abs(v21.dot(v31))) / pih * (kBins - 1));
    const float t2 = pcl_round_f(std::acos(std::abs(v23.dot(v31))) / pih * (kBins - 1));
    const float t3 = pcl_round_f(std::acos(std::abs(v23.dot(v21))) / pih * (kBins - 1));
    // acos of a rounded |dot| > 1 is NaN; stock PCL rejects such triples through an int
    // conversion that x86 turns into INT_MIN. Reject them explicitly, and keep the bin checks.
    if (std::isnan(t1) || std::isnan(t2) || std::isnan(t3)) continue;
    const int th1 = static_cast<int>(t1), th2 = static_cast<int>(t2), th3 = static_cast<int>(t3);
    if (th1 < 0 || th1 >= kBins || th2 < 0 || th2 >= kBins || th3 < 0 || th3 >= kBins) continue;

    // D2: the three side lengths, each classified by the voxels its line crosses.
    d2v.push_back(pcl::euclideanDistance(pc[index1], pc[index2]));
    d2v.push_back(pcl::euclideanDistance(pc[index1], pc[index3]));
    d2v.push_back(pcl::euclideanDistance(pc[index2], pc[index3]));
    int vxlcnt = 0, vxlcnt_sum = 0, p_cnt = 0;
    int pcnt[3];
    int voxel[3][3];
    voxel_of(p1, voxel[0]);
    voxel_of(p2, voxel[1]);
    voxel_of(p3, voxel[2]);
    static constexpr int kSide[3][2] = {{0, 1}, {0, 2}, {1, 2}};  // 1->2, 1->3, 2->3, as PCL
    for (int side = 0; side < 3; ++side) {
      const int* from = voxel[kSide[side][0]];
      const int* to = voxel[kSide[side][1]];
      wt_d2.push_back(line_class(grid, from[0], from[1], from[2], to[0], to[1], to[2], ratio,
                                 vxlcnt, pcnt[side]));
      if (wt_d2.back() == 2) h_mix_ratio[static_cast<int>(pcl_round_f(ratio * (kBins - 1)))]++;
      vxlcnt_sum += vxlcnt;
      p_cnt += pcnt[side];
    }

    // D3: the square root of the area (Heron's formula), and the A3 histograms by class.
    d3v.push_back(std::sqrt(std::sqrt(s * (s - a) * (s - b) * (s - c))));
    float* a3 = nullptr;
    if (vxlcnt_sum <= 21) {
      wt_d3.push_back(0);
      a3 = h_a3_out;
    } else if (p_cnt - vxlcnt_sum < 4) {
      wt_d3.push_back(1);
      a3 = h_a3_in;
    } else {
      wt_d3.push_back(static_cast<float>(vxlcnt_sum) / static_cast<float>(p_cnt));
      a3 = h_a3_mix;
    }
    a3[th1] += static_cast<float>(pcnt[2]) / 32.0f;
    a3[th2] += static_cast<float>(pcnt[0]) / 32.0f;
    a3[th3] += static_cast<float>(pcnt[1]) / 32.0f;
    ++accepted;
  }

  const float maxd2 = *std::max_element(d2v.begin(), d2v.end());
  const float maxd3 = *std::max_element(d3v.begin(), d3v.end());
  for (std::size_t i = 0; i < kSamples; ++i) {
    const int index = static_cast<int>(pcl_round_f(d3v[i] / maxd3 * (kBins - 1)));
    if (index < 0 || index >= kBins) continue;
    if (wt_d3[i] >= 0.999)
      h_d3_in[index]++;
    else if (wt_d3[i] <= 0.001)
      h_d3_out[index]++;
    else
      h_d3_mix[index]++;
  }
  for (std::size_t i = 0; i < d2v.size(); ++i) {
    const int index = static_cast<int>(pcl_round_f(d2v[i] / maxd2 * (kBins - 1)));
    if (index < 0 || index >= kBins) continue;
    if (wt_d2[i] == 0) h_in[index]++;
    if (wt_d2[i] == 1) h_out[index]++;
    if (wt_d2[i] == 2) h_mix[index]++;
  }

  // The ten histograms, weighted as PCL weights them, then normalised to sum 1.
  const float weights[10] = {0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 1.0f, 1.0f, 2.0f, 2.0f, 2.0f};
  const float* parts[10] = {h_a3_in, h_a3_out, h_a3_mix, h_d3_in, h_d3_out,
                            h_d3_mix, h_in,    h_out,    h_mix,   h_mix_ratio};
  // PCL halves h_in and h_mix_ratio once more before weighting them.
  const bool halved[10] = {false, false, false, false, false, false, true, false, false, true};
  EsfHistogram hist;
  for (int h = 0; h < 10; ++h)
    for (int i = 0; i < kBins; ++i)
      hist[h * kBins + i] = halved[h] ? parts[h][i] * 0.5f * weights[h] : parts[h][i] * weights[h];
  float sm = 0;
  for (const float v : hist) sm += v;
  for (float& v : hist) v /= sm;
  return hist;
}

Cloud to_cloud(const float* xyz, std::size_t count) {
  Cloud cloud;
  cloud.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    cloud[i].x = xyz[3 * i];
    cloud[i].y = xyz[3 * i + 1];
    cloud[i].z = xyz[3 * i + 2];
  }
  return cloud;
}

}  // namespace

EsfHistogram seeded_esf(const float* xyz, std::size_t count, std::uint32_t seed) {
  if (count < 3) throw DegenerateCloud("ESF needs at least 3 points");
  if (count > 0x7fffffffu) throw DegenerateCloud("more than 2^31 - 1 points: rand() cannot reach them");
  const Cloud scaled = scaled_to_grid(to_cloud(xyz, count));
  VoxelGrid grid;
  grid.mark(scaled);
  GlibcRandom random(seed);
  return compute(scaled, grid, random);
}

}  // namespace toolsub
