#include "report/dtw.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

namespace agnav::report {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The package's __reduce_by_half: means of pairs, an odd last point dropped.
std::vector<Vec3> Halve(const std::vector<Vec3>& x) {
  std::vector<Vec3> out(x.size() / 2);
  for (size_t i = 0; i < out.size(); ++i) {
    out[i] = (x[2 * i] + x[2 * i + 1]) / 2;
  }
  return out;
}

using Path = std::vector<std::pair<int, int>>;

// DTW of x and y inside a window given per row i as the columns
// [lo[i], hi[i]] (empty when lo > hi), rows contiguous; the warp path too
// when `path` is set. Cells are stored row by row: cost and which neighbour
// it came from.
double WindowDtw(const std::vector<Vec3>& x, const std::vector<Vec3>& y, const std::vector<int>& lo,
                 const std::vector<int>& hi, Path* path) {
  const int n = static_cast<int>(x.size());
  std::vector<size_t> offset(n + 1, 0);
  for (int i = 0; i < n; ++i) offset[i + 1] = offset[i] + std::max(0, hi[i] - lo[i] + 1);
  std::vector<double> cost(offset[n]);
  std::vector<uint8_t> from(path ? offset[n] : 0);  // 0 up (i-1, j), 1 left, 2 diagonal
  auto at = [&](int i, int j) -> double {
    if (i < 0 || j < 0) return i < 0 && j < 0 ? 0.0 : kInf;  // D[0, 0] = 0, the borders inf
    if (j < lo[i] || j > hi[i]) return kInf;
    return cost[offset[i] + (j - lo[i])];
  };
  for (int i = 0; i < n; ++i) {
    for (int j = lo[i]; j <= hi[i]; ++j) {
      const double dt = Distance(x[i], y[j]);
      // min() over (up, left, diagonal), each with dt added, the first minimum kept.
      double best = at(i - 1, j) + dt;
      uint8_t came = 0;
      const double left = at(i, j - 1) + dt;
      if (left < best) best = left, came = 1;
      const double diag = at(i - 1, j - 1) + dt;
      if (diag < best) best = diag, came = 2;
      cost[offset[i] + (j - lo[i])] = best;
      if (path) from[offset[i] + (j - lo[i])] = came;
    }
  }
  const int m = static_cast<int>(y.size());
  const double total = at(n - 1, m - 1);
  if (path) {
    path->clear();
    int i = n - 1, j = m - 1;
    while (i >= 0 && j >= 0 && j >= lo[i] && j <= hi[i]) {
      path->emplace_back(i, j);
      const uint8_t came = from[offset[i] + (j - lo[i])];
      if (came == 0) {
        --i;
      } else if (came == 1) {
        --j;
      } else {
        --i;
        --j;
      }
    }
    std::reverse(path->begin(), path->end());
  }
  return total;
}

// The package's __expand_window: the coarse path grown by `radius` cells,
// each coarse cell projected onto its 2 x 2 fine cells, then per fine row
// the columns from the previous row's first one on. The path is monotone,
// so every row of the grown path, and so of the window, is one run.
void ExpandWindow(const Path& coarse, int n, int m, int radius, std::vector<int>* lo,
                  std::vector<int>* hi) {
  const int nc = coarse.empty() ? 0 : coarse.back().first + 1;
  // Path columns per coarse row.
  std::vector<int> pmin(nc, std::numeric_limits<int>::max()), pmax(nc, -1);
  for (const auto& [i, j] : coarse) {
    pmin[i] = std::min(pmin[i], j);
    pmax[i] = std::max(pmax[i], j);
  }
  lo->assign(n, 0);
  hi->assign(n, -1);
  int start = 0;
  for (int f = 0; f < n; ++f) {
    const int k = f / 2;  // the coarse row over fine rows 2k and 2k + 1
    int glo = std::numeric_limits<int>::max(), ghi = std::numeric_limits<int>::min();
    for (int r = std::max(0, k - radius); r <= std::min(nc - 1, k + radius); ++r) {
      if (pmax[r] < 0) continue;
      glo = std::min(glo, pmin[r] - radius);
      ghi = std::max(ghi, pmax[r] + radius);
    }
    if (ghi < glo) continue;  // no window cell in this row
    const int l = std::max({2 * glo, start, 0}), h = std::min(2 * ghi + 1, m - 1);
    if (l > h) continue;
    (*lo)[f] = l;
    (*hi)[f] = h;
    start = l;
  }
}

double FastDtwLevel(const std::vector<Vec3>& x, const std::vector<Vec3>& y, int radius,
                    Path* path) {
  const int n = static_cast<int>(x.size()), m = static_cast<int>(y.size());
  std::vector<int> lo, hi;
  if (n < radius + 2 || m < radius + 2) {  // the package's plain dtw()
    lo.assign(n, 0);
    hi.assign(n, m - 1);
    return WindowDtw(x, y, lo, hi, path);
  }
  Path coarse;
  FastDtwLevel(Halve(x), Halve(y), radius, &coarse);
  ExpandWindow(coarse, n, m, radius, &lo, &hi);
  return WindowDtw(x, y, lo, hi, path);
}

}  // namespace

Result<DtwMethod> ParseDtwMethod(const std::string& name) {
  if (name == "fast") return DtwMethod::kFast;
  if (name == "exact") return DtwMethod::kExact;
  return Status::InvalidArgument("dtw must be fast or exact, not '" + name + "'");
}

const char* DtwMethodName(DtwMethod m) { return m == DtwMethod::kFast ? "fast" : "exact"; }

double Dtw(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  if (a.empty() || b.empty()) return kInf;
  std::vector<double> prev(b.size() + 1, kInf), cur(b.size() + 1, kInf);
  prev[0] = 0;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = kInf;
    for (size_t j = 1; j <= b.size(); ++j) {
      cur[j] = Distance(a[i - 1], b[j - 1]) + std::min({prev[j], cur[j - 1], prev[j - 1]});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

double FastDtw(const std::vector<Vec3>& a, const std::vector<Vec3>& b, int radius) {
  if (a.empty() || b.empty()) return kInf;
  return FastDtwLevel(a, b, std::max(0, radius), nullptr);
}

double DtwBy(DtwMethod m, const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return m == DtwMethod::kFast ? FastDtw(a, b, 1) : Dtw(a, b);
}

}  // namespace agnav::report
