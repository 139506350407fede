#include "ingest/synth_apartment.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "base/file.h"
#include "ingest/scene_import.h"
#include "ingest/synth_episodes.h"
#include "ingest/synth_textures.h"
#include "nav/navmesh.h"
#include "nav/query.h"

namespace agnav::ingest {
namespace {

using synth::Rgb;
using synth::Rng;
using V3 = std::array<double, 3>;

V3 Add(V3 a, V3 b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
V3 Mul(V3 a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double Len(V3 a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
V3 Cross(V3 a, V3 b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

constexpr double kInteriorWall = 0.12;  // wall thickness, metres
constexpr double kExteriorWall = 0.2;
constexpr double kTrimInset = 0.001;  // metres: wall ends inside the walls they meet
constexpr double kSignWidth = 0.64, kSignHeight = 0.16, kSignCenterY = 1.55;

// ---------------------------------------------------------------------------
// Materials and textures

enum class TexKind { kNone, kWood, kTile, kCarpet, kPaint, kFabric, kSign };

struct MaterialSpec {
  TexKind kind = TexKind::kNone;
  Rgb color = {200, 200, 200};
  Rgb color2 = {90, 90, 90};  // tile grout / sign text
  int tiles = 4;
  double uv_scale = 1.0;  // metres per texture repeat
  std::string text;       // sign text
};

class MaterialTable {
 public:
  explicit MaterialTable(uint64_t seed) : seed_(seed) {}

  int Get(const std::string& name, const MaterialSpec& spec) {
    if (auto it = index_.find(name); it != index_.end()) return it->second;
    GlbMaterial m;
    m.name = name;
    uint64_t tex_seed = seed_ + 7919 * (materials_.size() + 1);
    synth::Image img;
    switch (spec.kind) {
      case TexKind::kNone:
        m.base_color = {spec.color[0] / 255.f, spec.color[1] / 255.f, spec.color[2] / 255.f, 1.f};
        break;
      case TexKind::kWood:
        img = synth::WoodTexture(tex_seed, spec.color);
        break;
      case TexKind::kTile:
        img = synth::TileTexture(tex_seed, spec.color, spec.color2, spec.tiles);
        break;
      case TexKind::kCarpet:
        img = synth::CarpetTexture(tex_seed, spec.color);
        break;
      case TexKind::kPaint:
        img = synth::PaintTexture(tex_seed, spec.color);
        break;
      case TexKind::kFabric:
        img = synth::FabricTexture(tex_seed, spec.color);
        break;
      case TexKind::kSign:
        img = synth::SignTexture(spec.text, spec.color2, spec.color);
        break;
    }
    if (spec.kind != TexKind::kNone) {
      m.texture = static_cast<int>(images_.size());
      images_.push_back(synth::ToPng(img));
    }
    materials_.push_back(m);
    uv_scale_.push_back(spec.uv_scale);
    int id = static_cast<int>(materials_.size() - 1);
    index_[name] = id;
    return id;
  }
  double UvScale(int id) const { return uv_scale_[id]; }
  std::vector<GlbMaterial>& materials() { return materials_; }
  std::vector<std::vector<uint8_t>>& images() { return images_; }

 private:
  uint64_t seed_;
  std::map<std::string, int> index_;
  std::vector<GlbMaterial> materials_;
  std::vector<double> uv_scale_;
  std::vector<std::vector<uint8_t>> images_;
};

// ---------------------------------------------------------------------------
// Geometry: everything is built from quads, tessellated at emission time.

struct Quad {
  V3 p0, u, v;  // corner, right edge, up edge; front face = u x v
  int material;
  bool fit_uv;  // true: the texture fills the quad once (signs); false: world-tiled
};

class GeometryBuilder {
 public:
  void AddQuad(V3 p0, V3 u, V3 v, int material, bool fit_uv = false) {
    quads_.push_back({p0, u, v, material, fit_uv});
  }

  // Axis-aligned box; `faces` bit mask: 1 +x, 2 -x, 4 +y, 8 -y, 16 +z, 32 -z.
  // `mat[6]` per face in that order.
  void AddBox(V3 lo, V3 hi, const std::array<int, 6>& mat, int faces = 0x3F) {
    double dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    if (dx <= 0 || dy <= 0 || dz <= 0) return;
    if (faces & 1) AddQuad({hi[0], lo[1], hi[2]}, {0, 0, -dz}, {0, dy, 0}, mat[0]);
    if (faces & 2) AddQuad({lo[0], lo[1], lo[2]}, {0, 0, dz}, {0, dy, 0}, mat[1]);
    if (faces & 4) AddQuad({lo[0], hi[1], hi[2]}, {dx, 0, 0}, {0, 0, -dz}, mat[2]);
    if (faces & 8) AddQuad({lo[0], lo[1], lo[2]}, {dx, 0, 0}, {0, 0, dz}, mat[3]);
    if (faces & 16) AddQuad({lo[0], lo[1], hi[2]}, {dx, 0, 0}, {0, dy, 0}, mat[4]);
    if (faces & 32) AddQuad({hi[0], lo[1], lo[2]}, {-dx, 0, 0}, {0, dy, 0}, mat[5]);
  }
  void AddBox(V3 lo, V3 hi, int material, int faces = 0x3F) {
    AddBox(lo, hi, {material, material, material, material, material, material}, faces);
  }

  int64_t CountTriangles(double cell) const {
    int64_t n = 0;
    for (const Quad& q : quads_) n += 2 * Cells(Len(q.u), cell) * Cells(Len(q.v), cell);
    return n;
  }

  // Largest cell size whose tessellation reaches `target` triangles.
  double CellForTarget(int64_t target) const {
    if (target <= 0 || CountTriangles(1e9) >= target) return 1e9;
    double lo = 1e-3, hi = 100.0;
    for (int i = 0; i < 60; ++i) {
      double mid = std::sqrt(lo * hi);
      (CountTriangles(mid) >= target ? lo : hi) = mid;
    }
    return lo;
  }

  std::vector<GlbPrimitive> Emit(double cell, const MaterialTable& mats, int num_materials) const {
    std::vector<GlbPrimitive> prims(num_materials);
    for (int m = 0; m < num_materials; ++m) prims[m].material = m;
    for (const Quad& q : quads_) {
      GlbPrimitive& p = prims[q.material];
      double lu = Len(q.u), lv = Len(q.v);
      int64_t nu = Cells(lu, cell), nv = Cells(lv, cell);
      V3 n = Cross(q.u, q.v);
      n = Mul(n, 1.0 / Len(n));
      // World-projected UVs keep tiling continuous across neighbouring quads.
      int drop = std::abs(n[1]) > 0.5 ? 1 : (std::abs(n[0]) > 0.5 ? 0 : 2);
      int ua = drop == 0 ? 2 : 0, va = drop == 1 ? 2 : 1;
      double scale = mats.UvScale(q.material);
      uint32_t base = static_cast<uint32_t>(p.positions.size() / 3);
      for (int64_t j = 0; j <= nv; ++j) {
        for (int64_t i = 0; i <= nu; ++i) {
          double a = double(i) / nu, b = double(j) / nv;
          V3 pos = Add(q.p0, Add(Mul(q.u, a), Mul(q.v, b)));
          for (int k = 0; k < 3; ++k) p.positions.push_back(static_cast<float>(pos[k]));
          for (int k = 0; k < 3; ++k) p.normals.push_back(static_cast<float>(n[k]));
          if (q.fit_uv) {
            p.uvs.push_back(static_cast<float>(a));
            p.uvs.push_back(static_cast<float>(1.0 - b));
          } else {
            p.uvs.push_back(static_cast<float>(pos[ua] / scale));
            p.uvs.push_back(static_cast<float>(-pos[va] / scale));
          }
        }
      }
      for (int64_t j = 0; j < nv; ++j) {
        for (int64_t i = 0; i < nu; ++i) {
          uint32_t a = base + uint32_t(j * (nu + 1) + i), b = a + 1;
          uint32_t c = a + uint32_t(nu + 1) + 1, d = a + uint32_t(nu + 1);
          p.indices.insert(p.indices.end(), {a, b, c, a, c, d});
        }
      }
    }
    prims.erase(std::remove_if(prims.begin(), prims.end(),
                               [](const GlbPrimitive& p) { return p.indices.empty(); }),
                prims.end());
    return prims;
  }

 private:
  static int64_t Cells(double len, double cell) {
    return std::max<int64_t>(1, static_cast<int64_t>(std::ceil(len / cell - 1e-9)));
  }
  std::vector<Quad> quads_;
};

// ---------------------------------------------------------------------------
// Floor plan

struct Rect {
  double x0, z0, x1, z1;
  double Area() const { return (x1 - x0) * (z1 - z0); }
  bool Overlaps(const Rect& o, double margin = 0) const {
    return x0 < o.x1 + margin && o.x0 < x1 + margin && z0 < o.z1 + margin && o.z0 < z1 + margin;
  }
  bool Contains(const Rect& o) const {
    return o.x0 >= x0 && o.x1 <= x1 && o.z0 >= z0 && o.z1 <= z1;
  }
};

// A wall line: runs along x (axis 0, at z = c) or along z (axis 1, at x = c).
struct WallLine {
  int axis;
  double c, from, to;
  bool exterior;
};

struct Plan {
  std::vector<Rect> rects;
  std::vector<std::string> types;
  std::vector<WallLine> walls;
  std::vector<SynthDoor> doors;
  int hallway = -1;
};

// Splits [lo, hi] into n parts of at least `min_len`, with random proportions.
std::vector<double> SplitLength(Rng* rng, double lo, double hi, int n, double min_len) {
  std::vector<double> w(n);
  double sum = 0;
  for (double& x : w) sum += (x = rng->Uniform(0.8, 1.4));
  double free_len = (hi - lo) - n * min_len;
  std::vector<double> cuts = {lo};
  double pos = lo;
  for (int i = 0; i < n; ++i) {
    pos += min_len + std::max(0.0, free_len) * w[i] / sum;
    cuts.push_back(i == n - 1 ? hi : pos);
  }
  return cuts;
}

// Door between two rooms whose rects share an edge on `wall`; false if the overlap is too short.
bool MakeDoor(const Rect& a, const Rect& b, int ia, int ib, const WallLine& wall, double width,
              Rng* rng, SynthDoor* door) {
  double lo = wall.axis == 0 ? std::max(a.x0, b.x0) : std::max(a.z0, b.z0);
  double hi = wall.axis == 0 ? std::min(a.x1, b.x1) : std::min(a.z1, b.z1);
  double margin = width / 2 + 0.35;
  if (hi - lo < 2 * margin) return false;
  double t = rng->Uniform(lo + margin, hi - margin);
  door->room_a = ia;
  door->room_b = ib;
  door->axis = wall.axis;
  door->width = width;
  door->center =
      wall.axis == 0 ? std::array<double, 2>{t, wall.c} : std::array<double, 2>{wall.c, t};
  return true;
}

Plan MakePlan(Rng* rng, int rooms, double door_width) {
  Plan plan;
  if (rooms <= 3) {
    // Rooms in a row, each opening into the next.
    double depth = rng->Uniform(3.4, 4.6);
    auto cuts = SplitLength(rng, 0, rooms * rng->Uniform(3.4, 4.4), rooms, 3.0);
    for (int i = 0; i < rooms; ++i) plan.rects.push_back({cuts[i], 0, cuts[i + 1], depth});
    double len = cuts.back();
    plan.walls = {{0, 0, 0, len, true},
                  {0, depth, 0, len, true},
                  {1, 0, 0, depth, true},
                  {1, len, 0, depth, true}};
    for (int i = 0; i + 1 < rooms; ++i) {
      WallLine w{1, cuts[i + 1], 0, depth, false};
      plan.walls.push_back(w);
      SynthDoor d;
      if (MakeDoor(plan.rects[i], plan.rects[i + 1], i, i + 1, w, door_width, rng, &d)) {
        plan.doors.push_back(d);
      }
    }
  } else {
    // A hallway along x with rooms on both sides, every room opening onto it.
    int side_rooms = rooms - 1;
    int ka = (side_rooms + 1) / 2, kb = side_rooms / 2;
    double len = std::max(ka, kb) * rng->Uniform(3.2, 4.2);
    double da = rng->Uniform(3.3, 4.6), hw = rng->Uniform(1.4, 1.9), db = rng->Uniform(3.3, 4.6);
    double z_hall0 = da, z_hall1 = da + hw, z_total = da + hw + db;
    plan.rects.push_back({0, z_hall0, len, z_hall1});
    plan.hallway = 0;
    plan.walls = {{0, 0, 0, len, true},        {0, z_total, 0, len, true},
                  {1, 0, 0, z_total, true},    {1, len, 0, z_total, true},
                  {0, z_hall0, 0, len, false}, {0, z_hall1, 0, len, false}};
    for (int side = 0; side < 2; ++side) {
      int k = side == 0 ? ka : kb;
      double z0 = side == 0 ? 0 : z_hall1, z1 = side == 0 ? z_hall0 : z_total;
      auto cuts = SplitLength(rng, 0, len, k, 2.6);
      int first = static_cast<int>(plan.rects.size());
      for (int i = 0; i < k; ++i) {
        plan.rects.push_back({cuts[i], z0, cuts[i + 1], z1});
        int id = static_cast<int>(plan.rects.size() - 1);
        SynthDoor d;
        const WallLine& hall_wall = plan.walls[side == 0 ? 4 : 5];
        if (MakeDoor(plan.rects[0], plan.rects[id], 0, id, hall_wall, door_width, rng, &d)) {
          plan.doors.push_back(d);
        }
        if (i > 0) {
          WallLine w{1, cuts[i], z0, z1, false};
          plan.walls.push_back(w);
          // Some neighbours connect directly too (kitchen to living room, en-suite).
          if (rng->Chance(0.3) &&
              MakeDoor(plan.rects[id - 1], plan.rects[id], id - 1, id, w, door_width, rng, &d)) {
            plan.doors.push_back(d);
          }
        }
      }
      (void)first;
    }
  }
  // Room types: hallway fixed; largest room is the living room, smallest the
  // bathroom, the rest by decreasing area.
  int n = static_cast<int>(plan.rects.size());
  plan.types.assign(n, "");
  if (plan.hallway >= 0) plan.types[plan.hallway] = "hallway";
  std::vector<int> order;
  for (int i = 0; i < n; ++i) {
    if (i != plan.hallway) order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return plan.rects[a].Area() > plan.rects[b].Area(); });
  static const char* kRest[] = {"kitchen", "bedroom", "office",  "bedroom", "bathroom",
                                "bedroom", "office",  "kitchen", "bedroom"};
  if (!order.empty()) plan.types[order.front()] = "living_room";
  if (order.size() >= 2) plan.types[order.back()] = "bathroom";
  for (size_t i = 1; i + 1 < order.size(); ++i) plan.types[order[i]] = kRest[(i - 1) % 9];
  return plan;
}

std::string DisplayName(const std::string& type) {
  if (type == "living_room") return "LIVING ROOM";
  std::string s = type;
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// ---------------------------------------------------------------------------
// Furniture: parts in a local frame (x along the wall, centred; z away from
// the wall, 0 at the wall; y up), placed by 90-degree rotations.

struct Part {
  V3 lo, hi;
  std::string material;
};

struct Item {
  std::string type;
  double w, d;        // footprint along / away from the wall
  bool against_wall;  // false: free-standing near the room centre
  std::vector<Part> parts;
};

Item Box(const std::string& type, double w, double d, double h, const std::string& mat,
         bool wall = true) {
  return {type, w, d, wall, {{{-w / 2, 0, 0}, {w / 2, h, d}, mat}}};
}

Item Table(const std::string& type, double w, double d, double h, const std::string& mat,
           bool wall) {
  Item t{type, w, d, wall, {{{-w / 2, h - 0.04, 0}, {w / 2, h, d}, mat}}};
  const double l = 0.05;
  for (double sx : {-1.0, 1.0}) {
    for (double sz : {0.0, 1.0}) {
      double x = sx < 0 ? -w / 2 + 0.03 : w / 2 - 0.03 - l;
      double z = sz == 0 ? 0.03 : d - 0.03 - l;
      t.parts.push_back({{x, 0, z}, {x + l, h - 0.04, z + l}, mat});
    }
  }
  return t;
}

Item Chair() {
  Item c = Table("chair", 0.45, 0.45, 0.46, "wood_light", false);
  c.parts.push_back({{-0.225, 0.46, 0}, {0.225, 0.95, 0.05}, "wood_light"});
  return c;
}

std::vector<Item> ItemsFor(const std::string& type, Rng* rng) {
  std::vector<Item> items;
  if (type == "bedroom") {
    Item bed{"bed",
             1.6,
             2.0,
             true,
             {{{-0.8, 0, 0}, {0.8, 0.3, 2.0}, "wood_furniture"},
              {{-0.78, 0.3, 0.05}, {0.78, 0.52, 1.98}, "fabric_bed"},
              {{-0.8, 0, 0}, {0.8, 1.05, 0.08}, "wood_furniture"},
              {{-0.65, 0.52, 0.12}, {-0.05, 0.64, 0.45}, "fabric_pillow"},
              {{0.05, 0.52, 0.12}, {0.65, 0.64, 0.45}, "fabric_pillow"}}};
    items.push_back(bed);
    items.push_back(Box("nightstand", 0.45, 0.4, 0.5, "wood_light"));
    Item wardrobe = Box("wardrobe", 1.2, 0.6, 2.0, "wood_furniture");
    wardrobe.parts.push_back({{-0.01, 0.1, 0.6}, {0.01, 1.9, 0.61}, "black"});
    items.push_back(wardrobe);
  } else if (type == "kitchen") {
    Item counter{"counter",
                 2.2,
                 0.6,
                 true,
                 {{{-1.1, 0, 0}, {1.1, 0.88, 0.6}, "cabinet_white"},
                  {{-1.1, 0.88, 0}, {1.1, 0.92, 0.62}, "stone"},
                  {{-0.3, 0.92, 0.15}, {0.3, 0.95, 0.5}, "metal"}}};
    items.push_back(counter);
    items.push_back(Box("fridge", 0.7, 0.7, 1.85, "metal"));
    Item stove = Box("stove", 0.6, 0.6, 0.9, "black");
    for (double x : {-0.15, 0.15}) {
      for (double z : {0.15, 0.42})
        stove.parts.push_back({{x - 0.08, 0.9, z - 0.08}, {x + 0.08, 0.92, z + 0.08}, "metal"});
    }
    items.push_back(stove);
    items.push_back(Table("dining_table", 1.2, 0.8, 0.76, "wood_furniture", false));
    items.push_back(Chair());
    items.push_back(Chair());
  } else if (type == "bathroom") {
    items.push_back({"bathtub",
                     0.75,
                     1.6,
                     true,
                     {{{-0.375, 0, 0}, {0.375, 0.55, 1.6}, "porcelain"},
                      {{-0.3, 0.55, 0.08}, {0.3, 0.56, 1.52}, "water"}}});
    items.push_back({"toilet",
                     0.4,
                     0.7,
                     true,
                     {{{-0.2, 0, 0.2}, {0.2, 0.42, 0.7}, "porcelain"},
                      {{-0.2, 0, 0}, {0.2, 0.8, 0.2}, "porcelain"}}});
    items.push_back({"sink",
                     0.55,
                     0.45,
                     true,
                     {{{-0.1, 0, 0}, {0.1, 0.8, 0.2}, "porcelain"},
                      {{-0.275, 0.8, 0}, {0.275, 0.9, 0.45}, "porcelain"},
                      {{-0.25, 1.0, 0}, {0.25, 1.6, 0.02}, "mirror"}}});
  } else if (type == "living_room") {
    items.push_back({"sofa",
                     2.0,
                     0.9,
                     true,
                     {{{-1.0, 0, 0}, {1.0, 0.45, 0.9}, "fabric_sofa"},
                      {{-1.0, 0.45, 0}, {1.0, 0.85, 0.22}, "fabric_sofa"},
                      {{-1.0, 0.45, 0}, {-0.8, 0.62, 0.9}, "fabric_sofa"},
                      {{0.8, 0.45, 0}, {1.0, 0.62, 0.9}, "fabric_sofa"}}});
    items.push_back({"tv",
                     1.6,
                     0.45,
                     true,
                     {{{-0.8, 0, 0}, {0.8, 0.5, 0.45}, "wood_furniture"},
                      {{-0.6, 0.55, 0.1}, {0.6, 1.25, 0.15}, "black"}}});
    items.push_back(Table("coffee_table", 1.0, 0.5, 0.4, "wood_light", false));
    items.push_back({"armchair",
                     0.9,
                     0.85,
                     true,
                     {{{-0.45, 0, 0}, {0.45, 0.45, 0.85}, "fabric_sofa"},
                      {{-0.45, 0.45, 0}, {0.45, 0.85, 0.2}, "fabric_sofa"}}});
    items.push_back(Box("rug", 2.0, 1.4, 0.01, "fabric_rug", false));
    Item shelf = Box("bookshelf", 0.9, 0.3, 1.9, "wood_furniture");
    items.push_back(shelf);
  } else if (type == "hallway") {
    items.push_back(Box("shoe_cabinet", 1.0, 0.35, 0.9, "cabinet_white"));
    items.push_back({"plant",
                     0.45,
                     0.45,
                     true,
                     {{{-0.18, 0, 0.05}, {0.18, 0.4, 0.41}, "pot"},
                      {{-0.22, 0.4, 0.01}, {0.22, 1.2, 0.45}, "plant"}}});
    items.push_back({"coat_rack",
                     0.4,
                     0.4,
                     true,
                     {{{-0.03, 0, 0.17}, {0.03, 1.8, 0.23}, "metal"},
                      {{-0.2, 0, 0.0}, {0.2, 0.03, 0.4}, "metal"},
                      {{-0.2, 1.65, 0.17}, {0.2, 1.7, 0.23}, "metal"}}});
  } else if (type == "office") {
    // The monitor stands on the desk (one item, so it cannot be placed elsewhere).
    Item desk = Table("desk", 1.4, 0.7, 0.75, "wood_light", true);
    desk.parts.push_back({{-0.3, 0.8, 0.08}, {0.3, 1.15, 0.11}, "black"});
    desk.parts.push_back({{-0.05, 0.75, 0.07}, {0.05, 0.8, 0.22}, "black"});
    items.push_back(desk);
    items.push_back(Chair());
    Item shelf = Box("bookshelf", 0.9, 0.3, 1.9, "wood_furniture");
    static const char* kBooks[] = {"book_red", "book_blue", "book_green"};
    for (int s = 0; s < 4; ++s) {
      double y = 0.1 + s * 0.45;
      double x = -0.42;
      while (x < 0.38) {
        double bw = rng->Uniform(0.03, 0.07);
        shelf.parts.push_back({{x, y, 0.3},
                               {x + bw, y + rng->Uniform(0.22, 0.32), 0.31},
                               kBooks[rng->UniformInt(0, 2)]});
        x += bw + 0.005;
      }
    }
    items.push_back(shelf);
  }
  return items;
}

MaterialSpec SpecFor(const std::string& name) {
  static const std::map<std::string, MaterialSpec> kSpecs = {
      {"floor_wood", {TexKind::kWood, {168, 120, 78}, {}, 4, 1.6}},
      {"floor_hall", {TexKind::kWood, {140, 98, 64}, {}, 4, 1.6}},
      {"floor_kitchen", {TexKind::kTile, {226, 222, 212}, {120, 118, 112}, 4, 1.2}},
      {"floor_bathroom", {TexKind::kTile, {120, 170, 200}, {235, 235, 235}, 8, 0.8}},
      {"floor_bedroom", {TexKind::kCarpet, {190, 170, 140}, {}, 4, 1.0}},
      {"floor_office", {TexKind::kCarpet, {110, 115, 125}, {}, 4, 1.0}},
      {"paint_living_room", {TexKind::kPaint, {232, 222, 198}, {}, 4, 2.0}},
      {"paint_kitchen", {TexKind::kPaint, {236, 236, 226}, {}, 4, 2.0}},
      {"paint_bedroom", {TexKind::kPaint, {186, 204, 226}, {}, 4, 2.0}},
      {"paint_bathroom", {TexKind::kTile, {240, 240, 236}, {170, 170, 170}, 6, 1.0}},
      {"paint_hallway", {TexKind::kPaint, {214, 196, 170}, {}, 4, 2.0}},
      {"paint_office", {TexKind::kPaint, {196, 220, 196}, {}, 4, 2.0}},
      {"paint_exterior", {TexKind::kPaint, {200, 200, 200}, {}, 4, 2.0}},
      {"paint_ceiling", {TexKind::kPaint, {246, 246, 244}, {}, 4, 2.0}},
      {"trim", {TexKind::kNone, {230, 230, 230}}},
      {"wood_furniture", {TexKind::kWood, {112, 72, 44}, {}, 4, 1.0}},
      {"wood_light", {TexKind::kWood, {196, 160, 112}, {}, 4, 1.0}},
      {"fabric_bed", {TexKind::kFabric, {236, 232, 224}, {}, 4, 0.6}},
      {"fabric_pillow", {TexKind::kFabric, {200, 80, 70}, {}, 4, 0.4}},
      {"fabric_sofa", {TexKind::kFabric, {70, 96, 140}, {}, 4, 0.6}},
      {"fabric_rug", {TexKind::kCarpet, {150, 60, 50}, {}, 4, 1.0}},
      {"cabinet_white", {TexKind::kNone, {240, 240, 236}}},
      {"stone", {TexKind::kNone, {60, 60, 64}}},
      {"metal", {TexKind::kNone, {180, 184, 190}}},
      {"black", {TexKind::kNone, {20, 20, 22}}},
      {"porcelain", {TexKind::kNone, {248, 248, 250}}},
      {"water", {TexKind::kNone, {150, 200, 230}}},
      {"mirror", {TexKind::kNone, {200, 215, 225}}},
      {"pot", {TexKind::kNone, {170, 90, 50}}},
      {"plant", {TexKind::kNone, {50, 130, 60}}},
      {"book_red", {TexKind::kNone, {170, 40, 40}}},
      {"book_blue", {TexKind::kNone, {40, 60, 160}}},
      {"book_green", {TexKind::kNone, {40, 130, 70}}},
      {"sign_frame", {TexKind::kNone, {40, 40, 44}}},
  };
  auto it = kSpecs.find(name);
  CHECK(it != kSpecs.end());
  return it->second;
}

std::string FloorMaterial(const std::string& type) {
  if (type == "living_room") return "floor_wood";
  if (type == "hallway") return "floor_hall";
  return "floor_" + type;
}

// ---------------------------------------------------------------------------

class ApartmentBuilder {
 public:
  ApartmentBuilder(uint64_t seed, const ApartmentOptions& opt)
      : rng_(seed), mats_(seed ^ 0xA5A5A5A5ULL), opt_(opt) {}

  Apartment Build() {
    plan_ = MakePlan(&rng_, opt_.rooms, opt_.door_width_m);
    Apartment apt;
    std::map<std::string, int> type_count;
    for (size_t i = 0; i < plan_.rects.size(); ++i) {
      const Rect& r = plan_.rects[i];
      SynthRoom room;
      room.type = plan_.types[i];
      int n = ++type_count[room.type];
      room.name = DisplayName(room.type) + (n > 1 ? " " + std::to_string(n) : "");
      room.min = {r.x0, r.z0};
      room.max = {r.x1, r.z1};
      apt.rooms.push_back(room);
    }
    apt.doors = plan_.doors;
    rooms_ = &apt.rooms;
    AddFloorsAndCeilings();
    AddWalls();
    AddSigns(&apt);
    AddFurniture(&apt);
    double cell = geo_.CellForTarget(opt_.target_tris);
    int nmat = static_cast<int>(mats_.materials().size());
    apt.glb.primitives = geo_.Emit(cell, mats_, nmat);
    apt.glb.materials = mats_.materials();
    apt.glb.png_images = mats_.images();
    apt.triangles = geo_.CountTriangles(cell);
    return apt;
  }

 private:
  int Mat(const std::string& name) { return mats_.Get(name, SpecFor(name)); }

  // Index of the room containing (x, z), -1 outside.
  int RoomAt(double x, double z) const {
    for (size_t i = 0; i < plan_.rects.size(); ++i) {
      const Rect& r = plan_.rects[i];
      if (x > r.x0 && x < r.x1 && z > r.z0 && z < r.z1) return static_cast<int>(i);
    }
    return -1;
  }

  std::string PaintAt(double x, double z) const {
    int r = RoomAt(x, z);
    return r < 0 ? "paint_exterior" : "paint_" + plan_.types[r];
  }

  void AddFloorsAndCeilings() {
    for (size_t i = 0; i < plan_.rects.size(); ++i) {
      const Rect& r = plan_.rects[i];
      double dx = r.x1 - r.x0, dz = r.z1 - r.z0;
      geo_.AddQuad({r.x0, 0, r.z1}, {dx, 0, 0}, {0, 0, -dz}, Mat(FloorMaterial(plan_.types[i])));
      geo_.AddQuad({r.x0, opt_.wall_height_m, r.z0}, {dx, 0, 0}, {0, 0, dz}, Mat("paint_ceiling"));
    }
  }

  // Door intervals (along the wall) that lie on `w`.
  std::vector<std::pair<double, double>> DoorsOn(const WallLine& w) const {
    std::vector<std::pair<double, double>> out;
    for (const SynthDoor& d : plan_.doors) {
      double fixed = w.axis == 0 ? d.center[1] : d.center[0];
      double along = w.axis == 0 ? d.center[0] : d.center[1];
      if (d.axis == w.axis && std::abs(fixed - w.c) < 1e-9 && along > w.from && along < w.to) {
        out.emplace_back(along - d.width / 2, along + d.width / 2);
      }
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  void WallBox(const WallLine& w, double a, double b, double y0, double y1, double t) {
    double ext_a = a, ext_b = b;
    V3 lo, hi;
    if (w.axis == 0) {
      lo = {ext_a, y0, w.c - t / 2};
      hi = {ext_b, y1, w.c + t / 2};
    } else {
      lo = {w.c - t / 2, y0, ext_a};
      hi = {w.c + t / 2, y1, ext_b};
    }
    double mid = (a + b) / 2, eps = t / 2 + 0.01;
    // Faces: +x, -x, +y, -y, +z, -z. The long faces take the paint of the room they face.
    std::array<int, 6> m;
    m.fill(Mat("trim"));
    if (w.axis == 0) {
      m[4] = Mat(PaintAt(mid, w.c + eps));
      m[5] = Mat(PaintAt(mid, w.c - eps));
    } else {
      m[0] = Mat(PaintAt(w.c + eps, mid));
      m[1] = Mat(PaintAt(w.c - eps, mid));
    }
    geo_.AddBox(lo, hi, m, y0 > 0 ? 0x3F : 0x37);  // no bottom face on the floor
  }

  void AddWalls() {
    for (const WallLine& w : plan_.walls) {
      double t = w.exterior ? kExteriorWall : kInteriorWall;
      auto doors = DoorsOn(w);
      // Breakpoints: door edges and room edges, so each piece faces one room per side.
      // The wall's two ends stop 1 mm inside the walls they meet: an end face
      // flush with a crossing wall's face would z-fight with it.
      std::vector<double> cuts = {w.from - t / 2 + kTrimInset, w.to + t / 2 - kTrimInset};
      for (const auto& [a, b] : doors) {
        cuts.push_back(a);
        cuts.push_back(b);
      }
      for (const Rect& r : plan_.rects) {
        for (double e :
             w.axis == 0 ? std::array<double, 2>{r.x0, r.x1} : std::array<double, 2>{r.z0, r.z1}) {
          if (e > w.from + 1e-6 && e < w.to - 1e-6) cuts.push_back(e);
        }
      }
      std::sort(cuts.begin(), cuts.end());
      cuts.erase(std::unique(cuts.begin(), cuts.end(),
                             [](double a, double b) { return std::abs(a - b) < 1e-9; }),
                 cuts.end());
      for (size_t i = 0; i + 1 < cuts.size(); ++i) {
        double a = cuts[i], b = cuts[i + 1], mid = (a + b) / 2;
        bool in_door = false;
        for (const auto& [da, db] : doors) in_door |= mid > da && mid < db;
        if (in_door) {
          WallBox(w, a, b, opt_.door_height_m, opt_.wall_height_m, t);
        } else {
          WallBox(w, a, b, 0, opt_.wall_height_m, t);
        }
      }
    }
  }

  void AddSign(Apartment* apt, int door_index, int room, int other) {
    const SynthDoor& d = plan_.doors[door_index];
    const Rect& r = plan_.rects[room];
    WallLine w{d.axis, d.axis == 0 ? d.center[1] : d.center[0], 0, 0, false};
    double along = d.axis == 0 ? d.center[0] : d.center[1];
    double room_lo = d.axis == 0 ? r.x0 : r.z0, room_hi = d.axis == 0 ? r.x1 : r.z1;
    w.from = room_lo;
    w.to = room_hi;
    // Which side of the wall the room is on: the sign faces into it.
    double room_mid = d.axis == 0 ? (r.z0 + r.z1) / 2 : (r.x0 + r.x1) / 2;
    double side = room_mid > w.c ? 1.0 : -1.0;
    auto doors = DoorsOn(w);
    double offset = d.width / 2 + 0.15 + kSignWidth / 2;
    for (double dir : {1.0, -1.0}) {
      double s = along + dir * offset;
      double s0 = s - kSignWidth / 2, s1 = s + kSignWidth / 2;
      if (s0 < room_lo + 0.2 || s1 > room_hi - 0.2) continue;
      bool blocked = false;
      for (const auto& [a, b] : doors) blocked |= s0 < b + 0.05 && a - 0.05 < s1;
      if (blocked) continue;
      V3 normal = d.axis == 0 ? V3{0, 0, side} : V3{side, 0, 0};
      V3 up = {0, 1, 0};
      V3 right = Cross(Mul(normal, -1), up);  // viewer faces the wall
      double face = w.c + side * kInteriorWall / 2;
      V3 center = d.axis == 0 ? V3{s, kSignCenterY, face} : V3{face, kSignCenterY, s};
      V3 door_center = d.axis == 0 ? V3{along, kSignCenterY, face} : V3{face, kSignCenterY, along};
      double door_right =
          (door_center[0] - center[0]) * right[0] + (door_center[2] - center[2]) * right[2];
      const std::string& name = (*rooms_)[other].name;
      std::string text = door_right > 0 ? name + " >" : "< " + name;
      // Plate: a thin box standing 2 cm off the wall, with the text on its front.
      V3 half_u = Mul(right, kSignWidth / 2), half_v = {0, kSignHeight / 2, 0};
      V3 c0 = Add(center, Mul(normal, 0.0));
      V3 c1 = Add(center, Mul(normal, 0.02));
      V3 lo, hi;
      for (int k = 0; k < 3; ++k) {
        double a = std::min(
            {c0[k] - std::abs(half_u[k]) - half_v[k], c1[k] - std::abs(half_u[k]) - half_v[k]});
        double b = std::max(
            {c0[k] + std::abs(half_u[k]) + half_v[k], c1[k] + std::abs(half_u[k]) + half_v[k]});
        lo[k] = a;
        hi[k] = b;
      }
      geo_.AddBox(lo, hi, Mat("sign_frame"));
      MaterialSpec spec{TexKind::kSign, {244, 240, 228}, {28, 40, 90}, 0, 1.0, text};
      int mat = mats_.Get("sign_" + text, spec);
      V3 p0 = Add(Add(c1, Mul(normal, 0.001)), Mul(Add(half_u, half_v), -1));
      geo_.AddQuad(p0, Mul(right, kSignWidth), {0, kSignHeight, 0}, mat, /*fit_uv=*/true);
      SynthSign sign{text, room, door_index, center, normal};
      apt->signs.push_back(sign);
      // Keep furniture from covering the sign.
      keep_clear_.push_back(Rect{std::min(lo[0], hi[0]) - (d.axis == 1 ? 0.6 : 0),
                                 std::min(lo[2], hi[2]) - (d.axis == 0 ? 0.6 : 0),
                                 std::max(lo[0], hi[0]) + (d.axis == 1 ? 0.6 : 0),
                                 std::max(lo[2], hi[2]) + (d.axis == 0 ? 0.6 : 0)});
      return;
    }
  }

  void AddSigns(Apartment* apt) {
    for (size_t i = 0; i < plan_.doors.size(); ++i) {
      const SynthDoor& d = plan_.doors[i];
      AddSign(apt, static_cast<int>(i), d.room_a, d.room_b);
      AddSign(apt, static_cast<int>(i), d.room_b, d.room_a);
    }
    // Door clearance: nothing may stand in front of a doorway on either side.
    for (const SynthDoor& d : plan_.doors) {
      double hw = d.width / 2 + 0.35, depth = 1.1;
      if (d.axis == 0) {
        keep_clear_.push_back(
            {d.center[0] - hw, d.center[1] - depth, d.center[0] + hw, d.center[1] + depth});
      } else {
        keep_clear_.push_back(
            {d.center[0] - depth, d.center[1] - hw, d.center[0] + depth, d.center[1] + hw});
      }
    }
  }

  void AddFurniture(Apartment* apt) {
    for (size_t ri = 0; ri < plan_.rects.size(); ++ri) {
      const Rect& r = plan_.rects[ri];
      const double inset = kExteriorWall / 2 + 0.02;
      Rect inner{r.x0 + inset, r.z0 + inset, r.x1 - inset, r.z1 - inset};
      std::vector<Rect> placed;
      for (const Item& item : ItemsFor(plan_.types[ri], &rng_)) {
        for (int attempt = 0; attempt < 40; ++attempt) {
          // Side 0: against z0 facing +z; 1: z1 facing -z; 2: x0 facing +x; 3: x1 facing -x.
          int side = rng_.UniformInt(0, 3);
          bool along_x = side < 2;
          double wall_len = along_x ? inner.x1 - inner.x0 : inner.z1 - inner.z0;
          if (wall_len < item.w + 0.1) continue;
          double t = rng_.Uniform(item.w / 2 + 0.05, wall_len - item.w / 2 - 0.05);
          double depth_from_wall = 0;
          if (!item.against_wall) {
            double room_depth = along_x ? inner.z1 - inner.z0 : inner.x1 - inner.x0;
            depth_from_wall = rng_.Uniform(room_depth * 0.3,
                                           std::max(room_depth * 0.3, room_depth * 0.7 - item.d));
          }
          // World transform of a local point (x along wall, z into room).
          auto to_world = [&](double lx, double lz) -> std::array<double, 2> {
            double a = (along_x ? inner.x0 : inner.z0) + t;
            lz += depth_from_wall;
            switch (side) {
              case 0:
                return {a + lx, inner.z0 + lz};
              case 1:
                return {a - lx, inner.z1 - lz};
              case 2:
                return {inner.x0 + lz, a - lx};
              default:
                return {inner.x1 - lz, a + lx};
            }
          };
          auto fp0 = to_world(-item.w / 2, 0), fp1 = to_world(item.w / 2, item.d);
          Rect fp{std::min(fp0[0], fp1[0]), std::min(fp0[1], fp1[1]), std::max(fp0[0], fp1[0]),
                  std::max(fp0[1], fp1[1])};
          if (!inner.Contains(fp)) continue;
          bool clash = false;
          for (const Rect& k : keep_clear_) clash |= fp.Overlaps(k);
          for (const Rect& p : placed) clash |= fp.Overlaps(p, 0.08);
          if (clash) continue;
          placed.push_back(fp);
          SynthObject obj{item.type, static_cast<int>(ri), {fp.x0, 0, fp.z0}, {fp.x1, 0, fp.z1}};
          for (const Part& part : item.parts) {
            auto a = to_world(part.lo[0], part.lo[2]), b = to_world(part.hi[0], part.hi[2]);
            V3 lo{std::min(a[0], b[0]), part.lo[1], std::min(a[1], b[1])};
            V3 hi{std::max(a[0], b[0]), part.hi[1], std::max(a[1], b[1])};
            obj.max[1] = std::max(obj.max[1], hi[1]);
            geo_.AddBox(lo, hi, Mat(part.material), lo[1] > 0 ? 0x3F : 0x37);
          }
          apt->objects.push_back(obj);
          break;
        }
      }
    }
  }

  Rng rng_;
  MaterialTable mats_;
  ApartmentOptions opt_;
  Plan plan_;
  GeometryBuilder geo_;
  std::vector<Rect> keep_clear_;
  const std::vector<SynthRoom>* rooms_ = nullptr;
};

}  // namespace

Json Apartment::LayoutJson() const {
  Json j = {{"format", "agnav-synth-layout"}, {"version", 1}, {"frame", "y-up metres (glTF)"}};
  j["rooms"] = Json::array();
  for (const SynthRoom& r : rooms) {
    j["rooms"].push_back(
        {{"type", r.type}, {"name", r.name}, {"min_xz", r.min}, {"max_xz", r.max}});
  }
  j["doors"] = Json::array();
  for (const SynthDoor& d : doors) {
    j["doors"].push_back({{"rooms", {d.room_a, d.room_b}},
                          {"center_xz", d.center},
                          {"wall_axis", d.axis == 0 ? "x" : "z"},
                          {"width", d.width}});
  }
  j["signs"] = Json::array();
  for (const SynthSign& s : signs) {
    j["signs"].push_back({{"text", s.text},
                          {"room", s.room},
                          {"door", s.door},
                          {"center", s.center},
                          {"normal", s.normal}});
  }
  j["objects"] = Json::array();
  for (const SynthObject& o : objects) {
    j["objects"].push_back({{"type", o.type}, {"room", o.room}, {"min", o.min}, {"max", o.max}});
  }
  j["triangles"] = triangles;
  return j;
}

Status ApartmentOptions::Validate() const {
  if (rooms < 2 || rooms > 16) {
    return Status::InvalidArgument("rooms must be in [2, 16], not " + std::to_string(rooms));
  }
  if (target_tris < 0 || target_tris > 50'000'000) {
    return Status::InvalidArgument("target_tris must be in [0, 50000000]");
  }
  if (!(wall_height_m >= 2.2 && wall_height_m <= 10)) {
    return Status::InvalidArgument("wall_height_m must be in [2.2, 10] metres");
  }
  if (!(door_height_m >= 1.6 && door_height_m < wall_height_m)) {
    return Status::InvalidArgument("door_height_m must be in [1.6, wall_height_m) metres");
  }
  if (!(door_width_m >= 0.5 && door_width_m <= 2.0)) {
    return Status::InvalidArgument("door_width_m must be in [0.5, 2] metres");
  }
  return Status::Ok();
}

Json ApartmentOptions::ToJson() const {
  return Json{{"rooms", rooms},
              {"target_tris", target_tris},
              {"wall_height_m", wall_height_m},
              {"door_width_m", door_width_m},
              {"door_height_m", door_height_m}};
}

Result<ApartmentOptions> ApartmentOptions::FromConfig(ConfigReader* r) {
  ApartmentOptions o;
  RETURN_IF_ERROR(r->Get("rooms", &o.rooms));
  RETURN_IF_ERROR(r->Get("target_tris", &o.target_tris));
  RETURN_IF_ERROR(r->Get("wall_height_m", &o.wall_height_m));
  RETURN_IF_ERROR(r->Get("door_width_m", &o.door_width_m));
  RETURN_IF_ERROR(r->Get("door_height_m", &o.door_height_m));
  RETURN_IF_ERROR(r->InContext(o.Validate()));
  return o;
}

Status SynthOptions::Validate() const {
  if (scenes < 1 || scenes > 1000) return Status::InvalidArgument("scenes must be in [1, 1000]");
  if (episodes < 0 || episodes > 100000) {
    return Status::InvalidArgument("episodes must be in [0, 100000]");
  }
  if (split.empty()) return Status::InvalidArgument("split must not be empty");
  return apartment.Validate().WithContext("apartment");
}

Json SynthOptions::ToJson() const {
  return Json{{"scenes", scenes},
              {"seed", seed},
              {"episodes", episodes},
              {"split", split},
              {"apartment", apartment.ToJson()}};
}

Result<SynthOptions> SynthOptions::FromConfig(ConfigReader* r) {
  SynthOptions o;
  int64_t seed = static_cast<int64_t>(o.seed);
  RETURN_IF_ERROR(r->Get("out_dir", &o.out_dir));
  RETURN_IF_ERROR(r->Get("scenes", &o.scenes));
  RETURN_IF_ERROR(r->Get("seed", &seed));
  RETURN_IF_ERROR(r->Get("episodes", &o.episodes));
  RETURN_IF_ERROR(r->Get("split", &o.split));
  o.seed = static_cast<uint64_t>(seed);
  ASSIGN_OR_RETURN(ConfigReader apt, r->Child("apartment"));
  ASSIGN_OR_RETURN(o.apartment, ApartmentOptions::FromConfig(&apt));
  RETURN_IF_ERROR(apt.Finish());
  RETURN_IF_ERROR(r->InContext(o.Validate()));
  return o;
}

Result<Apartment> GenerateApartment(uint64_t seed, const ApartmentOptions& options) {
  RETURN_IF_ERROR(options.Validate());
  ApartmentBuilder builder(seed, options);
  return builder.Build();
}

Result<SynthOutput> WriteSynthDataset(const SynthOptions& options) {
  RETURN_IF_ERROR(options.Validate());
  std::string dir = options.out_dir + "/scenes";
  RETURN_IF_ERROR(MakeDirs(dir));
  SynthOutput out;
  Json episodes = Json::array(), gt = Json::object();
  for (int i = 0; i < options.scenes; ++i) {
    uint64_t scene_seed =
        Rng(options.seed * 0x9E3779B97F4A7C15ULL + static_cast<uint64_t>(i)).Next();
    ASSIGN_OR_RETURN(Apartment apt, GenerateApartment(scene_seed, options.apartment));
    char id[32];
    std::snprintf(id, sizeof(id), "synth_%03d", i);
    SynthSceneFile f;
    f.scene_id = id;
    f.glb_path = dir + "/" + f.scene_id + ".glb";
    f.layout_path = dir + "/" + f.scene_id + ".layout.json";
    std::vector<uint8_t> glb = WriteGlb(apt.glb);
    RETURN_IF_ERROR(WriteFileAtomic(f.glb_path, glb));
    Json layout = apt.LayoutJson();
    layout["scene_id"] = f.scene_id;
    layout["seed"] = options.seed;
    RETURN_IF_ERROR(WriteFileAtomic(f.layout_path, layout.dump(1) + "\n"));
    f.triangles = apt.triangles;
    f.bytes = glb.size();
    f.rooms = static_cast<int>(apt.rooms.size());
    f.doors = static_cast<int>(apt.doors.size());
    f.signs = static_cast<int>(apt.signs.size());
    f.objects = static_cast<int>(apt.objects.size());
    // Scene i gets ceil or floor of episodes / scenes (the first ones the
    // extra); its ids are contiguous, following the previous scene's.
    f.episodes =
        options.episodes / options.scenes + (i < options.episodes % options.scenes ? 1 : 0);
    if (f.episodes > 0) {
      ASSIGN_OR_RETURN(SceneMesh mesh, ImportScene({f.glb_path}, SceneImportOptions{}, nullptr));
      ASSIGN_OR_RETURN(auto navmesh, nav::NavMesh::Bake(mesh, nav::NavMeshSettings{}));
      ASSIGN_OR_RETURN(auto query, nav::NavQuery::Create(*navmesh));
      int64_t first_id = 1 + static_cast<int64_t>(episodes.size());
      ASSIGN_OR_RETURN(auto eps,
                       GenerateEpisodes(apt, *query, "scenes/" + f.scene_id + ".glb", f.episodes,
                                        first_id, scene_seed ^ 0xE915, EpisodeGenOptions{}));
      for (auto& e : eps) {
        gt[std::to_string(e.episode["episode_id"].get<int64_t>())] = std::move(e.gt);
        episodes.push_back(std::move(e.episode));
      }
    }
    out.scenes.push_back(f);
  }
  if (!episodes.empty()) {
    RETURN_IF_ERROR(MakeDirs(options.out_dir + "/episodes"));
    out.episodes = static_cast<int>(episodes.size());
    out.episodes_path = options.out_dir + "/episodes/" + options.split + ".json.gz";
    out.gt_path = options.out_dir + "/episodes/" + options.split + "_gt.json.gz";
    RETURN_IF_ERROR(WriteGzipFileAtomic(out.episodes_path, Json{{"episodes", episodes}}.dump()));
    RETURN_IF_ERROR(WriteGzipFileAtomic(out.gt_path, gt.dump()));
  }
  return out;
}

}  // namespace agnav::ingest
