#include "ingest/synth_episodes.h"

#include <cmath>

#include "base/utf8.h"
#include "ingest/synth_textures.h"
#include "nav/follower.h"

namespace agnav::ingest {
namespace {

using nav::Vec3;

int RoomAt(const Apartment& apt, double x, double z, double margin = 0) {
  for (size_t i = 0; i < apt.rooms.size(); ++i) {
    const SynthRoom& r = apt.rooms[i];
    if (x > r.min[0] + margin && x < r.max[0] - margin && z > r.min[1] + margin &&
        z < r.max[1] - margin) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

std::string RoomName(const Apartment& apt, int r) { return "the " + AsciiLower(apt.rooms[r].name); }

std::string ObjectName(const std::string& type) {
  std::string s = type;
  for (char& c : s)
    if (c == '_') c = ' ';
  return s;
}

// Door between rooms a and b, -1 if none.
int DoorBetween(const Apartment& apt, int a, int b) {
  for (size_t i = 0; i < apt.doors.size(); ++i) {
    const SynthDoor& d = apt.doors[i];
    if ((d.room_a == a && d.room_b == b) || (d.room_a == b && d.room_b == a))
      return static_cast<int>(i);
  }
  return -1;
}

std::string TurnPhrase(double turn) {
  double deg = turn * 180 / M_PI;
  if (deg > 135 || deg < -135) return "turn around";
  if (deg > 30) return "turn left";
  if (deg < -30) return "turn right";
  return "go straight";
}

// Densifies a polyline at `step` metres.
std::vector<Vec3> Densify(const std::vector<Vec3>& pts, double step) {
  std::vector<Vec3> out;
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    double len = std::hypot(pts[i + 1][0] - pts[i][0], pts[i + 1][2] - pts[i][2]);
    int n = std::max(1, static_cast<int>(len / step));
    for (int k = 0; k < n; ++k) {
      double t = double(k) / n;
      out.push_back({pts[i][0] + t * (pts[i + 1][0] - pts[i][0]),
                     pts[i][1] + t * (pts[i + 1][1] - pts[i][1]),
                     pts[i][2] + t * (pts[i + 1][2] - pts[i][2])});
    }
  }
  if (!pts.empty()) out.push_back(pts.back());
  return out;
}

}  // namespace

std::string DescribePath(const Apartment& apt, const PathDescription& d, uint64_t seed) {
  synth::Rng rng(seed);
  std::vector<std::string> sentences;
  auto cap = [](std::string s) {
    if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
    return s;
  };
  std::string first;
  std::string start_turn = TurnPhrase(d.start_turn_rad);
  if (start_turn != "go straight") first = start_turn + " and ";
  if (d.passages.empty()) {
    sentences.push_back(cap(first + "walk across " + RoomName(apt, d.start_room)) + ".");
  } else {
    const auto& p0 = d.passages[0];
    static const char* kExit[] = {"walk out of ", "leave ", "exit "};
    first += kExit[rng.UniformInt(0, 2)] + RoomName(apt, p0.from_room);
    // The sign beside a door names the room behind it.
    if (!p0.sign.empty())
      first += " through the door with the sign that says " + apt.rooms[p0.to_room].name;
    first += " into " + RoomName(apt, p0.to_room);
    sentences.push_back(cap(first) + ".");
    for (size_t i = 1; i < d.passages.size(); ++i) {
      const auto& p = d.passages[i];
      std::string turn = TurnPhrase(d.passages[i].turn_rad);
      std::string s;
      std::string name = AsciiLower(apt.rooms[p.to_room].name);
      if (!p.sign.empty()) {
        const std::string& text = apt.rooms[p.to_room].name;
        s = turn == "go straight" ? "go through the door with the sign that says " + text +
                                        " into " + RoomName(apt, p.to_room)
                                  : turn + " at the sign that says " + text + " and enter " +
                                        RoomName(apt, p.to_room);
      } else {
        static const char* kEnter[] = {"enter ", "go into ", "walk into "};
        s = (turn == "go straight" ? std::string("continue straight and ") : turn + " and ") +
            kEnter[rng.UniformInt(0, 2)] + RoomName(apt, p.to_room);
      }
      sentences.push_back(cap(s) + ".");
    }
  }
  if (!d.landmark.empty()) {
    static const char* kStop[] = {"Stop next to the ", "Wait beside the ", "Stop by the "};
    sentences.push_back(kStop[rng.UniformInt(0, 2)] + ObjectName(d.landmark) + ".");
  } else {
    sentences.push_back("Stop once you are inside " + RoomName(apt, d.goal_room) + ".");
  }
  std::string out;
  for (const auto& s : sentences) out += (out.empty() ? "" : " ") + s;
  return out;
}

Result<std::vector<SynthEpisode>> GenerateEpisodes(const Apartment& apt, const nav::NavQuery& q,
                                                   const std::string& scene_path, int count,
                                                   int64_t first_id, uint64_t seed,
                                                   const EpisodeGenOptions& o) {
  synth::Rng rng(seed);
  uint64_t nav_rng = seed ^ 0x5DEECE66DULL;
  const nav::NavMesh& mesh = q.mesh();
  const int island = mesh.LargestIsland();
  nav::FollowerOptions follower;
  follower.stop_m = o.follower_stop_m;
  follower.max_actions = o.max_actions;
  std::vector<SynthEpisode> out;
  for (int e = 0; e < count; ++e) {
    bool made = false;
    for (int attempt = 0; attempt < o.max_tries && !made; ++attempt) {
      ASSIGN_OR_RETURN(Vec3 start, q.RandomPoint(&nav_rng, island));
      ASSIGN_OR_RETURN(Vec3 goal, q.RandomPoint(&nav_rng, island));
      int rs = RoomAt(apt, start[0], start[2], 0.3), rg = RoomAt(apt, goal[0], goal[2], 0.3);
      if (rs < 0 || rg < 0 || rs == rg) continue;
      if (apt.rooms[rg].type == "hallway") continue;  // goals are rooms one can name a landmark in
      nav::GeodesicPath path = q.Geodesic(start, {goal});
      if (!path.reachable || path.distance_m < o.min_geodesic_m ||
          path.distance_m > o.max_geodesic_m)
        continue;
      double yaw = rng.Uniform(-M_PI, M_PI);
      auto followed = nav::FollowShortestPath(q, start, yaw, goal, follower);
      if (!followed.ok()) continue;  // stuck or too long: draw another pair
      const std::vector<Vec3>& locations = followed->locations;
      const std::vector<int>& actions = followed->actions;

      // Rooms along the path, and the doors between them.
      PathDescription d;
      d.start_room = rs;
      d.goal_room = rg;
      std::vector<Vec3> dense = Densify(path.points, 0.1);
      std::vector<int> rooms;
      std::vector<size_t> entry_index;
      for (size_t i = 0; i < dense.size(); ++i) {
        int r = RoomAt(apt, dense[i][0], dense[i][2], 0.08);
        if (r >= 0 && (rooms.empty() || rooms.back() != r)) {
          rooms.push_back(r);
          entry_index.push_back(i);
        }
      }
      if (rooms.front() != rs || rooms.back() != rg) continue;
      std::vector<Vec3> reference = {start};
      bool ok = true;
      for (size_t i = 1; i < rooms.size(); ++i) {
        int door = DoorBetween(apt, rooms[i - 1], rooms[i]);
        if (door < 0) {
          ok = false;
          break;
        }
        const SynthDoor& dd = apt.doors[door];
        nav::Snap snap = q.SnapPoint({dd.center[0], start[1], dd.center[1]});
        if (!snap.found) {
          ok = false;
          break;
        }
        reference.push_back(snap.point);
        size_t k = entry_index[i];
        size_t before = k >= 8 ? k - 8 : 0, after = std::min(dense.size() - 1, k + 8);
        size_t before2 = before >= 5 ? before - 5 : 0,
               after2 = std::min(dense.size() - 1, after + 5);
        double h_in = nav::HeadingTowards(dense[before2], dense[before]),
               h_out = nav::HeadingTowards(dense[after], dense[after2]);
        PathDescription::Passage passage{rooms[i - 1], rooms[i], door, nav::WrapAngle(h_out - h_in),
                                         ""};
        for (const SynthSign& s : apt.signs) {
          if (s.door == door && s.room == rooms[i - 1]) passage.sign = s.text;
        }
        d.passages.push_back(passage);
      }
      if (!ok) continue;
      reference.push_back(goal);
      d.start_turn_rad = nav::WrapAngle(
          nav::HeadingTowards(dense[0], dense[std::min<size_t>(dense.size() - 1, 10)]) - yaw);
      double best = 2.5;
      for (const SynthObject& obj : apt.objects) {
        if (obj.room != rg || obj.type == "rug") continue;
        double cx = (obj.min[0] + obj.max[0]) / 2, cz = (obj.min[2] + obj.max[2]) / 2;
        double dist = std::hypot(cx - goal[0], cz - goal[2]);
        if (dist < best) {
          best = dist;
          d.landmark = obj.type;
        }
      }
      SynthEpisode ep;
      int64_t id = first_id + e;
      Json ref = Json::array();
      for (const Vec3& p : reference) ref.push_back(p);
      ep.episode = {{"episode_id", id},
                    {"trajectory_id", id},
                    {"scene_id", scene_path},
                    {"start_position", start},
                    {"start_rotation", {0.0, std::sin(yaw / 2), 0.0, std::cos(yaw / 2)}},
                    {"info", {{"geodesic_distance", path.distance_m}}},
                    {"goals", Json::array({{{"position", goal}, {"radius", o.goal_radius_m}}})},
                    {"instruction", {{"instruction_text", DescribePath(apt, d, rng.Next())}}},
                    {"reference_path", ref}};
      int forwards = 0;
      for (int a : actions) forwards += a == static_cast<int>(nav::Action::kForward);
      Json locs = Json::array();
      for (const Vec3& p : locations) locs.push_back(p);
      ep.gt = {{"locations", locs}, {"forward_steps", forwards}, {"actions", actions}};
      out.push_back(std::move(ep));
      made = true;
    }
    if (!made) {
      return Status::Internal("could not place episode " + std::to_string(first_id + e) + " in " +
                              scene_path + " (no start/goal pair in different rooms " +
                              std::to_string(o.min_geodesic_m) + "-" +
                              std::to_string(o.max_geodesic_m) + " m apart)");
    }
  }
  return out;
}

}  // namespace agnav::ingest
