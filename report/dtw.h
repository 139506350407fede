// Dynamic time warping between two 3-D paths (Euclidean point distance), as
// nDTW needs it (DESIGN.md section 7).
//
// FastDtw is FastDTW (Salvador & Chan 2007) exactly as the Python `fastdtw`
// package computes it, the DTW behind every published VLN-CE nDTW (VLN-CE's
// default sets TASK.NDTW.FDTW = True): both paths are halved (mean of each
// pair, an odd last point dropped) until either is shorter than radius + 2,
// the coarse warp path is grown by `radius` cells and projected onto the
// finer grid, and DTW runs inside that window. Ties prefer (i-1, j), then
// (i, j-1), then (i-1, j-1), as the package's min() does, so the paths, the
// windows and the costs agree number for number. It is an approximation:
// where a path turns back it can exceed exact DTW.
//
// Neither allocates per cell: memory is O(|a| + |b|) a level for FastDtw
// and O(|b|) for Dtw.
//
// Thread safety: free functions over values.
#pragma once

#include <string>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"

namespace agnav::report {

enum class DtwMethod { kFast, kExact };
Result<DtwMethod> ParseDtwMethod(const std::string& name);  // fast | exact
const char* DtwMethodName(DtwMethod m);

// Exact DTW; +inf when either path is empty.
double Dtw(const std::vector<Vec3>& a, const std::vector<Vec3>& b);
// FastDTW with `radius` >= 0; +inf when either path is empty.
double FastDtw(const std::vector<Vec3>& a, const std::vector<Vec3>& b, int radius = 1);
double DtwBy(DtwMethod m, const std::vector<Vec3>& a, const std::vector<Vec3>& b);

}  // namespace agnav::report
