// Procedural apartments for `agnav synth`: several room types (bedroom,
// kitchen, bathroom, living room, hallway, office) from a BSP floor plan,
// walls with thickness and door openings, floors and ceilings, furniture that
// characterises each room, procedural textures (wood, tiles, carpet, paint,
// fabric) and wall signs with readable text beside every doorway ("KITCHEN >"),
// so instructions like "turn left at the sign that says KITCHEN" are possible.
//
// Frame: glTF's (metres, +Y up); the floor is y = 0. Output is a pure
// function of (seed, options): the same seed gives byte-identical files.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "base/config.h"
#include "base/status.h"
#include "ingest/glb_writer.h"

namespace agnav::ingest {

struct ApartmentOptions {
  int rooms = 6;            // [2, 16]
  int64_t target_tris = 0;  // 0 = natural tessellation; else subdivide faces to about this many
  double wall_height_m = 2.7;
  double door_width_m = 0.9;
  double door_height_m = 2.1;

  Status Validate() const;  // messages name the keys (rooms, target_tris, ...)
  Json ToJson() const;
  static Result<ApartmentOptions> FromConfig(ConfigReader* reader);  // the caller finishes it
};

struct SynthRoom {
  std::string type;  // bedroom | kitchen | bathroom | living_room | hallway | office
  std::string name;  // what its signs say, e.g. "BEDROOM 2"
  std::array<double, 2> min = {0, 0}, max = {0, 0};  // (x, z) metres
};

struct SynthDoor {
  int room_a = 0, room_b = 0;
  std::array<double, 2> center = {0, 0};  // (x, z)
  int axis = 0;                           // wall runs along x (0) or z (1)
  double width = 0.9;
};

struct SynthSign {
  std::string text;
  int room = 0;  // room it is seen from
  int door = 0;  // door it stands beside
  std::array<double, 3> center = {0, 0, 0};
  std::array<double, 3> normal = {0, 0, 0};  // facing into `room`
};

struct SynthObject {
  std::string type;  // bed, sofa, fridge, ...
  int room = 0;
  std::array<double, 3> min = {0, 0, 0}, max = {0, 0, 0};
};

struct Apartment {
  std::vector<SynthRoom> rooms;
  std::vector<SynthDoor> doors;
  std::vector<SynthSign> signs;
  std::vector<SynthObject> objects;
  GlbScene glb;
  int64_t triangles = 0;
  Json LayoutJson() const;  // rooms, doors, signs, objects (for episode generation)
};

Result<Apartment> GenerateApartment(uint64_t seed, const ApartmentOptions& options);

struct SynthOptions {
  std::string out_dir;
  int scenes = 2;
  uint64_t seed = 1;
  ApartmentOptions apartment;
  int episodes = 0;           // in total, spread over the scenes; 0 = scenes only
  std::string split = "val";  // episodes/<split>.json.gz and <split>_gt.json.gz

  Status Validate() const;
  Json ToJson() const;  // out_dir is left out: it does not change what is written
  // Keys out_dir, scenes, seed, episodes, split and `apartment` (a mapping);
  // the caller finishes `reader`.
  static Result<SynthOptions> FromConfig(ConfigReader* reader);
};

struct SynthSceneFile {
  std::string scene_id;
  std::string glb_path, layout_path;
  int64_t triangles = 0;
  uint64_t bytes = 0;
  int rooms = 0, doors = 0, signs = 0, objects = 0;
  int episodes = 0;
};

struct SynthOutput {
  std::vector<SynthSceneFile> scenes;
  std::string episodes_path, gt_path;  // empty without episodes
  int episodes = 0;
};

// Writes <out>/scenes/<scene_id>.glb and <scene_id>.layout.json for each scene
// (ids synth_000, synth_001, ...; each scene's seed derives from `seed` and
// its index) and, with episodes, <out>/episodes/<split>.json.gz and
// <split>_gt.json.gz (R2R-CE format; the navmesh is baked from the written
// glb with Habitat's settings, exactly as ingest will bake it).
Result<SynthOutput> WriteSynthDataset(const SynthOptions& options);

}  // namespace agnav::ingest
