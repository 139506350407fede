// The navigation mesh: baked with Recast from a scene using Habitat's
// NavMeshSettings, or imported from a Habitat `.navmesh` file. Its on-disk
// form is Recast's NavMeshSet tile format ("MSET", version 1), the format
// habitat-sim reads and writes, so agnav and Habitat can share navmeshes.
//
// Thread safety: a NavMesh is immutable after construction; share it by
// const reference and give each thread its own NavQuery (nav/query.h).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "base/config.h"
#include "base/geometry.h"
#include "base/status.h"
#include "store/scene_mesh.h"

class dtNavMesh;

namespace agnav::nav {

// habitat-sim's NavMeshSettings defaults (identical in 0.1.7 and master).
struct NavMeshSettings {
  double cell_size_m = 0.05;             // xz voxel size, (0, 1]
  double cell_height_m = 0.2;            // y voxel size, (0, 1]
  double agent_height_m = 1.5;           // clearance needed above the floor
  double agent_radius_m = 0.1;           // walls are eroded by this much
  double agent_max_climb_m = 0.2;        // highest ledge/step walked up, [0, agent_height_m]
  double agent_max_slope_deg = 45.0;     // [0, 90)
  double region_min_size = 20.0;         // cells (side of a square); smaller islands dropped
  double region_merge_size = 20.0;       // cells; smaller regions merged into neighbours
  double edge_max_len = 12.0;            // world units / cell size (as Habitat)
  double edge_max_error = 1.3;           // cells
  int verts_per_poly = 6;                // [3, 6]
  double detail_sample_dist = 6.0;       // cells; < 0.9 disables detail sampling
  double detail_sample_max_error = 1.0;  // cell heights
  bool filter_low_hanging_obstacles = true;
  bool filter_ledge_spans = true;
  bool filter_walkable_low_height_spans = true;

  Status Validate() const;
  Json ToJson() const;
  // Reads keys of the same names from `reader`; unknown keys are errors (via Finish()).
  static Result<NavMeshSettings> FromConfig(ConfigReader* reader);
};

// What Recast is given, derived from the settings as habitat-sim's
// PathFinder::Impl::build derives it: in float arithmetic (0.2f / 0.2f is
// one cell of climb), so the same settings bake the same navmesh.
struct RecastCells {
  int walkable_height;            // cells: ceil(agent_height / cell_height)
  int walkable_climb;             // cells: floor(agent_max_climb / cell_height)
  int walkable_radius;            // cells: ceil(agent_radius / cell_size)
  int max_edge_len;               // cells: edge_max_len / cell_size
  int min_region_area;            // cells^2: region_min_size^2
  int merge_region_area;          // cells^2: region_merge_size^2
  float detail_sample_dist;       // metres: cell_size * detail_sample_dist (0 below 0.9)
  float detail_sample_max_error;  // metres: cell_height * detail_sample_max_error
};
RecastCells DerivedCells(const NavMeshSettings& settings);

// The walk flag of a ground polygon (habitat-sim's POLYFLAGS_WALK); queries
// pass only polygons that have it.
inline constexpr unsigned short kNavPolyFlagWalk = 0x01;

struct BakeStats {
  double seconds = 0;
  int polygons = 0;
  int vertices = 0;
  int grid_width = 0, grid_height = 0;
};

// Owns its dtNavMesh (freed with dtFreeNavMesh): move-only, never copied.
class NavMesh {
 public:
  ~NavMesh();
  NavMesh(const NavMesh&) = delete;
  NavMesh& operator=(const NavMesh&) = delete;

  // Bakes a navmesh for `mesh` (one tile covering the scene, as Habitat does).
  static Result<std::unique_ptr<NavMesh>> Bake(const SceneMesh& mesh,
                                               const NavMeshSettings& settings,
                                               BakeStats* stats = nullptr);
  // Parses NavMeshSet bytes (Habitat .navmesh / our pack section); `origin` names them in errors.
  static Result<std::unique_ptr<NavMesh>> FromNavMeshSet(const std::string& bytes,
                                                         const std::string& origin);
  // Serialises as a NavMeshSet (what habitat-sim's PathFinder::loadNavMesh reads).
  std::string ToNavMeshSet() const;

  const dtNavMesh* detour() const { return mesh_.get(); }
  int polygon_count() const;
  // Every walkable polygon's vertices (metres), for drawing floor plans.
  std::vector<std::vector<Vec3>> PolygonOutlines() const;
  // Connected components of the walkable polygons, as habitat-sim's
  // IslandSystem floods them (over links to polygons with the walk flag):
  // island id per polygon, each island's walkable area (m^2, on the ground
  // plane) and radius (m, habitat's island_radius: the largest distance of
  // its polygons' vertices from their mean).
  int island_count() const { return static_cast<int>(island_area_.size()); }
  int IslandOfPoly(unsigned int poly_ref) const;
  double IslandArea(int island) const { return island_area_[island]; }
  double IslandRadius(int island) const { return island_radius_[island]; }
  // habitat-sim's island_area and navigable_area: the 3-D area (m^2) of the
  // walkable polygons' detail triangles, of one island and of them all.
  double IslandSurfaceArea(int island) const { return island_surface_area_[island]; }
  double NavigableArea() const { return navigable_area_; }
  // The island of largest walkable area (where episodes and bench poses are drawn); -1 if none.
  int LargestIsland() const;
  // Bounds of all polygons (metres).
  std::array<float, 3> bounds_min() const { return bmin_; }
  std::array<float, 3> bounds_max() const { return bmax_; }

 private:
  NavMesh() = default;
  Status Index();                               // islands, bounds
  size_t PolyKey(unsigned int poly_ref) const;  // index into poly_island_
  // One island: every polygon reachable from `first`, and its area and radius.
  void FloodIsland(unsigned int first);
  static float IslandRadiusOf(const std::vector<Eigen::Vector3f>& verts);
  // Flags polygons of no area disabled, as habitat-sim does on build and load.
  void DisableZeroAreaPolys();
  struct DetourFree {
    void operator()(dtNavMesh* m) const;
  };
  std::unique_ptr<dtNavMesh, DetourFree> mesh_;
  std::vector<int> poly_island_;  // by tile index * max polys + poly index
  int max_polys_per_tile_ = 0;
  std::vector<double> island_area_, island_radius_, island_surface_area_;
  double navigable_area_ = 0;
  std::array<float, 3> bmin_{}, bmax_{};
};

}  // namespace agnav::nav
