#include "sim/episode_facts.h"

namespace agnav::sim {

Json EpisodeFacts(const store::Episode& ep, const nav::NavQuery& query, const Vec3& start) {
  std::vector<Vec3> goals;
  Json goal_list = Json::array();
  for (const auto& g : ep.goals) {
    goals.push_back(g.position);
    goal_list.push_back({{"position", g.position}, {"radius", g.radius}});
  }
  const nav::GeodesicPath d0 = query.Geodesic(ep.start_position, goals);
  return Json{{"start", start},
              {"start_distance_m", d0.reachable ? d0.distance_m : ep.geodesic_distance.value_or(0)},
              {"reference", ep.has_gt ? ep.gt_locations : ep.reference_path},
              {"goals", goal_list}};
}

}  // namespace agnav::sim
