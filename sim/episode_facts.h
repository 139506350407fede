// What a stored episode keeps of its dataset episode, so that re-scoring
// and the report need neither the dataset nor the simulator (DESIGN.md
// section 7): the snapped start, the geodesic start distance d0, the
// reference path (the gt locations when ingested) and the goals. The run
// and trajectory import both store it; one function, so they cannot drift.
//
// Thread safety: a pure function of its arguments (the query is only read).
#pragma once

#include "base/config.h"
#include "base/geometry.h"
#include "nav/query.h"
#include "store/dataset.h"

namespace agnav::sim {

// {start, start_distance_m, reference, goals: [{position, radius}]}; `start`
// is the position the episode starts from (snapped by the caller's rule).
// d0 falls back to the dataset's geodesic_distance where the navmesh has no
// path.
Json EpisodeFacts(const store::Episode& ep, const nav::NavQuery& query, const Vec3& start);

}  // namespace agnav::sim
