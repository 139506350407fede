// agnav nav geodesic | path | export
#include <cstdio>
#include <map>

#include "cli/command.h"
#include "cli/parse.h"
#include "nav/scene_nav.h"
#include "sim/scene_session.h"

namespace agnav::cli {
namespace {

struct NavFlags {
  std::string dataset, scene, from, to, out;
  nav::QueryMode query = nav::QueryMode::kHabitat;
};

struct LoadedNav {
  std::unique_ptr<sim::SceneSession> session;
  std::unique_ptr<nav::NavQuery> query;
  const nav::NavMesh* mesh = nullptr;
};

Result<LoadedNav> Load(const NavFlags& f) {
  ASSIGN_OR_RETURN(auto dataset, store::Dataset::Open(f.dataset, /*create=*/false));
  sim::SceneSessionOptions so;
  so.render = false;
  LoadedNav n;
  ASSIGN_OR_RETURN(n.session, sim::SceneSession::Open(dataset.get(), f.scene, so));
  nav::NavQueryOptions qo;
  qo.mode = f.query;
  ASSIGN_OR_RETURN(n.query, n.session->NewQuery(qo));
  n.mesh = &n.session->navmesh();
  return n;
}

Result<Outcome> Geodesic(const NavFlags& f, bool with_path) {
  ASSIGN_OR_RETURN(nav::Vec3 from, ParseVec3(f.from, "--from"));
  ASSIGN_OR_RETURN(nav::Vec3 to, ParseVec3(f.to, "--to"));
  ASSIGN_OR_RETURN(LoadedNav n, Load(f));
  nav::GeodesicPath p = n.query->Geodesic(from, {to});
  nav::Snap a = n.query->SnapPoint(from), b = n.query->SnapPoint(to);
  Json path = Json::array();
  for (const auto& pt : p.points) path.push_back(pt);
  Json j = {{"scene", f.scene},
            {"reachable", p.reachable},
            {"partial", p.partial},
            {"hit_limit", p.hit_limit},
            {"query", NameOf<nav::QueryMode>(nav::kQueryModes, f.query)},
            {"distance_m", p.reachable || p.partial ? Json(p.distance_m) : Json(nullptr)},
            {"path", path},
            {"from_snapped", a.found ? Json(a.point) : Json(nullptr)},
            {"to_snapped", b.found ? Json(b.point) : Json(nullptr)},
            {"from_snap_distance_m", a.distance_m},
            {"to_snap_distance_m", b.distance_m},
            {"from_island", n.query->IslandAt(from)},
            {"to_island", n.query->IslandAt(to)}};
  if (p.reachable) {
    std::fprintf(stderr, "geodesic distance %.4f m over %zu path points\n", p.distance_m,
                 p.points.size());
    if (with_path) {
      for (const auto& pt : p.points)
        std::fprintf(stderr, "  %.4f %.4f %.4f\n", pt[0], pt[1], pt[2]);
    }
  } else if (p.partial) {
    std::fprintf(stderr, "partial: the path search ran out of budget %.4f m along the way\n",
                 p.distance_m);
  } else if (p.hit_limit) {
    std::fprintf(stderr,
                 "no path: the search ran past habitat-sim's budget (%d nodes, %d polygons), "
                 "which answers no path (--query large searches further)\n",
                 nav::kHabitatMaxNodes, nav::kHabitatMaxPolys);
  } else {
    std::fprintf(stderr, "unreachable: %s\n",
                 !a.found || !b.found ? "a point is off the navmesh"
                                      : "the points are on different islands");
  }
  return Outcome{j};
}

}  // namespace

void AddNavCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* navc = app->add_subcommand("nav", "navmesh queries and export");
  navc->require_subcommand(1);
  for (const char* name : {"geodesic", "path"}) {
    auto f = std::make_shared<NavFlags>();
    bool with_path = std::string(name) == "path";
    CLI::App* c = navc->add_subcommand(
        name, with_path ? "shortest path on the navmesh" : "geodesic distance on the navmesh");
    c->add_option("--dataset", f->dataset, "dataset directory")->required();
    c->add_option("--scene", f->scene, "scene id")->required();
    c->add_option("--from", f->from, "start x,y,z (metres)")->required();
    c->add_option("--to", f->to, "goal x,y,z (metres)")->required();
    c->add_option("--query", f->query,
                  "habitat (habitat-sim's PathFinder: 2048 nodes, 256 polygons) or large")
        ->transform(CLI::CheckedTransformer(std::map<std::string, nav::QueryMode>{
            {"habitat", nav::QueryMode::kHabitat}, {"large", nav::QueryMode::kLarge}}))
        ->capture_default_str();
    Bind(c, flags, exit_code, [f, with_path]() { return Geodesic(*f, with_path); });
  }
  auto e = std::make_shared<NavFlags>();
  CLI::App* ex = navc->add_subcommand("export", "write the scene's navmesh as a Habitat .navmesh");
  ex->add_option("--dataset", e->dataset, "dataset directory")->required();
  ex->add_option("--scene", e->scene, "scene id")->required();
  ex->add_option("--out", e->out, "output .navmesh file")->required();
  Bind(ex, flags, exit_code, [e]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(nav::NavMeshExport x, nav::ExportNavMesh(e->dataset, e->scene, e->out));
    std::fprintf(stderr, "wrote %s (%llu bytes, %d polygons, %d islands)\n", e->out.c_str(),
                 static_cast<unsigned long long>(x.bytes), x.polygons, x.islands);
    return Outcome{Json{{"scene", e->scene},
                        {"out", e->out},
                        {"bytes", x.bytes},
                        {"polygons", x.polygons},
                        {"islands", x.islands}}};
  });
}

}  // namespace agnav::cli
