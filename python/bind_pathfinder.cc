// agnav.PathFinder: the scene's navmesh as habitat_sim.PathFinder, over
// nav/'s habitat queries (agnav.habitat wraps the underscored names).
#include "python/binding.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "base/status.h"
#include "nav/navmesh.h"
#include "nav/query.h"

namespace agnav::python {

template <typename Fn>
std::invoke_result_t<Fn, const nav::NavQuery&, const Vec3&> PathFinder::AtPoint(const PointArg& p,
                                                                                Fn fn) {
  const Vec3 point = ToVec3(p, "point");
  SceneLock lock(s_->mu);
  return fn(*s_->query, point);
}

nav::GeodesicPath PathFinder::Path(const Vec3& from, const std::vector<Vec3>& goals) {
  GilFreeLock lock(s_->mu);
  return s_->query->Geodesic(from, goals);
}

double PathFinder::GeodesicDistance(const PointArg& a, const PointArg& b) {
  nav::GeodesicPath p = Path(ToVec3(a, "a"), {ToVec3(b, "b")});
  return p.reachable ? p.distance_m : std::numeric_limits<double>::infinity();
}

py::list PathFinder::FindPath(const PointArg& a, const PointArg& b) {
  nav::GeodesicPath p = Path(ToVec3(a, "a"), {ToVec3(b, "b")});
  return p.reachable ? PointList(p.points) : py::list();
}

py::tuple PathFinder::SnapPoint(const PointArg& p) { return SnapPointOnIsland(p, -1); }

bool PathFinder::IsNavigable(const PointArg& p, double max_y_delta) {
  return AtPoint(
      p, [&](const nav::NavQuery& q, const Vec3& x) { return q.IsNavigable(x, max_y_delta); });
}

double PathFinder::IslandRadius(const PointArg& p) {
  return AtPoint(p, [](const nav::NavQuery& q, const Vec3& x) { return q.IslandRadius(x); });
}

double PathFinder::DistanceToClosestObstacle(const PointArg& p, double max_search_radius) {
  return AtPoint(p, [&](const nav::NavQuery& q, const Vec3& x) {
    return q.DistanceToClosestObstacle(x, max_search_radius);
  });
}

int PathFinder::Island(const PointArg& p) {
  return AtPoint(p, [](const nav::NavQuery& q, const Vec3& x) { return q.IslandAt(x); });
}

py::tuple PathFinder::FindPathTo(const PointArg& start, const PointsArg& ends) {
  const Vec3 from = ToVec3(start, "requested_start");
  nav::GeodesicPath p = Path(from, ToVec3s(ends, "requested end"));
  if (!p.reachable) return py::make_tuple(std::numeric_limits<double>::infinity(), py::list());
  return py::make_tuple(p.distance_m, PointList(p.points));
}

py::tuple PathFinder::TryStep(const PointArg& start, const PointArg& end, bool sliding) {
  const Vec3 from = ToVec3(start, "start"), to = ToVec3(end, "end");
  SceneLock lock(s_->mu);
  const Vec3 r = s_->query->TryStep(from, to, sliding).position;
  return py::make_tuple(r[0], r[1], r[2]);
}

py::tuple PathFinder::SnapPointOnIsland(const PointArg& p, int island) {
  const nav::Snap s = AtPoint(
      p, [&](const nav::NavQuery& q, const Vec3& x) { return q.SnapPointOnIsland(x, island); });
  if (!s.found) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return py::make_tuple(nan, nan, nan);
  }
  return py::make_tuple(s.point[0], s.point[1], s.point[2]);
}

py::tuple PathFinder::RandomNavigablePoint(int max_tries, int island) {
  SceneLock lock(s_->mu);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < std::max(1, max_tries); ++i) {
    Result<Vec3> p = s_->query->RandomPoint(&s_->rng, island);
    if (p.ok()) return py::make_tuple((*p)[0], (*p)[1], (*p)[2]);
    if (p.status().code() == Status::Code::kNotFound) break;
  }
  return py::make_tuple(nan, nan, nan);
}

void PathFinder::Seed(uint64_t seed) {
  SceneLock lock(s_->mu);
  s_->rng = seed;
}

py::tuple PathFinder::ClosestObstacle(const PointArg& p, double max_search_radius) {
  const nav::ObstacleHit h = AtPoint(p, [&](const nav::NavQuery& q, const Vec3& x) {
    return q.ClosestObstacle(x, max_search_radius);
  });
  return py::make_tuple(py::make_tuple(h.position[0], h.position[1], h.position[2]),
                        py::make_tuple(h.normal[0], h.normal[1], h.normal[2]), h.distance_m);
}

int PathFinder::NumIslands() const { return s_->query->mesh().island_count(); }

double PathFinder::IslandArea(int island) const {
  const nav::NavMesh& m = s_->query->mesh();
  if (island < 0) return m.NavigableArea();
  if (island >= m.island_count()) {
    throw py::value_error("island_index " + std::to_string(island) + " is not one of the " +
                          std::to_string(m.island_count()) + " islands");
  }
  return m.IslandSurfaceArea(island);
}

py::tuple PathFinder::Bounds() const {
  const auto lo = s_->query->mesh().bounds_min(), hi = s_->query->mesh().bounds_max();
  return py::make_tuple(py::make_tuple(lo[0], lo[1], lo[2]), py::make_tuple(hi[0], hi[1], hi[2]));
}

py::array PathFinder::TopDownView(float meters_per_pixel, float height) {
  if (!(meters_per_pixel > 0)) throw py::value_error("meters_per_pixel must be > 0");
  const auto lo = s_->query->mesh().bounds_min(), hi = s_->query->mesh().bounds_max();
  const int cols = static_cast<int>(std::abs(lo[0] - hi[0]) / meters_per_pixel);
  const int rows = static_cast<int>(std::abs(lo[2] - hi[2]) / meters_per_pixel);
  if (double(rows) * cols > 1e8) throw py::value_error("the top-down view would be too large");
  std::vector<bool> cells(size_t(rows) * cols);
  {
    GilFreeLock lock(s_->mu);
    float z = std::min(lo[2], hi[2]);
    for (int r = 0; r < rows; ++r, z += meters_per_pixel) {
      float x = std::min(lo[0], hi[0]);
      for (int c = 0; c < cols; ++c, x += meters_per_pixel) {
        cells[size_t(r) * cols + c] = s_->query->IsNavigable({x, height, z}, 0.5);
      }
    }
  }
  py::array_t<bool> out({rows, cols});
  auto view = out.mutable_unchecked<2>();
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) view(r, c) = cells[size_t(r) * cols + c];
  }
  return out;
}

void BindPathFinder(py::module_& m) {
  py::class_<PathFinder>(m, "PathFinder", "The scene's navmesh, as habitat_sim.PathFinder.")
      .def("geodesic_distance", &PathFinder::GeodesicDistance, py::arg("a"), py::arg("b"),
           "Shortest walkable distance from a to b in metres; inf across islands.")
      .def("find_path", &PathFinder::FindPath, py::arg("a"), py::arg("b"),
           "The shortest path's corner points from a to b ([] when unreachable).")
      .def("snap_point", &PathFinder::SnapPoint, py::arg("point"),
           "The nearest navmesh point (NaNs when none is within Habitat's search box).")
      .def("is_navigable", &PathFinder::IsNavigable, py::arg("point"), py::arg("max_y_delta") = 0.5,
           "Whether the point is on the navmesh, as habitat-sim says it: within 1 cm of it "
           "across and max_y_delta metres of its floor.")
      .def("island_radius", &PathFinder::IslandRadius, py::arg("point"),
           "The radius (m) of the point's island, as habitat-sim's; 0 off the navmesh.")
      .def("distance_to_closest_obstacle", &PathFinder::DistanceToClosestObstacle, py::arg("point"),
           py::arg("max_search_radius") = 2.0,
           "Metres from the point's snapped position to the navmesh boundary, searched within "
           "max_search_radius (returned when none is nearer); inf off the navmesh.")
      .def("island", &PathFinder::Island, py::arg("point"),
           "The island (connected component) of the point; -1 off the navmesh.")
      .def("_find_path", &PathFinder::FindPathTo, py::arg("requested_start"),
           py::arg("requested_ends"),
           "(geodesic distance, points) to the nearest end; (inf, []) when none is reachable.")
      .def("_try_step", &PathFinder::TryStep, py::arg("start"), py::arg("end"), py::arg("sliding"),
           "habitat-sim's tryStep (sliding) or tryStep without sliding: where the step ends.")
      .def("_snap_point", &PathFinder::SnapPointOnIsland, py::arg("point"), py::arg("island_index"),
           "The nearest navmesh point of that island (-1: any); NaNs when none is in the box.")
      .def("_random_navigable_point", &PathFinder::RandomNavigablePoint, py::arg("max_tries"),
           py::arg("island_index"),
           "A uniform navmesh point (of the island when >= 0) from seed()'s stream; NaNs if none.")
      .def("_seed", &PathFinder::Seed, py::arg("seed"),
           "Seeds the stream of _random_navigable_point.")
      .def("_closest_obstacle", &PathFinder::ClosestObstacle, py::arg("point"),
           py::arg("max_search_radius"),
           "((x, y, z) of the nearest boundary point, its normal, distance); distance = "
           "max_search_radius when none is nearer.")
      .def("_num_islands", &PathFinder::NumIslands, "The navmesh's islands.")
      .def("_island_area", &PathFinder::IslandArea, py::arg("island_index"),
           "The island's walkable area in m^2 (-1: the whole navmesh's).")
      .def("_bounds", &PathFinder::Bounds, "((min x, y, z), (max x, y, z)) of the navmesh.")
      .def("_topdown_view", &PathFinder::TopDownView, py::arg("meters_per_pixel"),
           py::arg("height"),
           "habitat-sim's get_topdown_view: a bool grid, rows along z, columns along x.");
}

}  // namespace agnav::python
