#include "review/html_report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <set>

#include "agent/harness.h"
#include "agent/images.h"
#include "base/file.h"
#include "render/renderer.h"
#include "report/rescore.h"
#include "review/output_dir.h"
#include "sim/scene_session.h"
#include "store/dataset.h"
#include "store/response_cache.h"
#include "store/run_store.h"

namespace agnav::review {
namespace {

using report::HtmlEscape;

const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd",
                          "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};

const char* kStyle =
    "body{font-family:sans-serif;margin:2em;max-width:1200px}"
    "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 6px;"
    "text-align:right}th{text-align:left}tr.group td{text-align:left;font-style:italic;"
    "background:#f2f2f2}.caption,.note{font-size:90%;color:#444}img{margin:2px;"
    "border:1px solid #ccc}pre{white-space:pre-wrap;background:#f8f8f8;padding:4px}"
    "details{margin:0.5em 0}.ci{font-size:80%;color:#555;white-space:nowrap}"
    "svg.view{margin:2px;border:1px solid #ccc}.views{display:flex;flex-wrap:wrap}";

std::string Page(const std::string& title, const std::string& body) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" +
         HtmlEscape(title) + "</title><style>" + kStyle + "</style></head><body>\n" + body +
         "</body></html>\n";
}

std::string Fmt(double v, int decimals = 2) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

struct Series {
  std::string name;
  std::vector<std::pair<double, double>> points;
};

// Round tick spacing for an axis from 0 to `max`: 1, 2 or 5 x 10^k, at
// most `most` intervals (0, 5, 10, ... rather than 0, 6.2, 12.5, ...).
double TickStep(double max, int most = 5) {
  if (!(max > 0) || !std::isfinite(max)) return 1;
  const double raw = max / most, mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw - 1e-12 * mag) return m * mag;
  }
  return 10 * mag;
}

// A tick value as text, with as many decimals as the step needs.
std::string TickText(double v, double step) {
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  return Fmt(v, std::max(0, decimals));
}

// A line plot as inline SVG; y from 0 to y_max (or the data's maximum),
// rounded up to a tick; the axes sit a little below 0 so that a series at
// zero shows as a line of its own.
std::string LinePlot(const std::string& title, const std::string& x_label,
                     const std::string& y_label, const std::vector<Series>& series,
                     double y_max = 0) {
  const double W = 560, H = 300, L = 55, R = 190, T = 30, B = 45;
  double x_max = 1;
  const bool fixed = y_max > 0;
  for (const Series& s : series) {
    for (const auto& [x, y] : s.points) {
      x_max = std::max(x_max, x);
      if (!fixed && std::isfinite(y)) y_max = std::max(y_max, y);
    }
  }
  if (!(y_max > 0)) y_max = 1;
  const double y_step = TickStep(y_max), x_step = std::max(1.0, TickStep(x_max));
  y_max = std::ceil(y_max / y_step - 1e-9) * y_step;
  x_max = std::ceil(x_max / x_step - 1e-9) * x_step;
  const double y_lo = -0.04 * y_max;  // the axis, below the zero line
  auto px = [&](double x) { return L + (W - L - R) * x / x_max; };
  auto py = [&](double y) { return H - B - (H - T - B) * (y - y_lo) / (y_max - y_lo); };
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Fmt(W, 0) +
                    "\" height=\"" + Fmt(H, 0) + "\" role=\"img\"><title>" + HtmlEscape(title) +
                    "</title><text x=\"" + Fmt(L, 0) + "\" y=\"18\" font-size=\"14\">" +
                    HtmlEscape(title) + "</text>";
  out += "<line x1=\"" + Fmt(L) + "\" y1=\"" + Fmt(py(y_lo)) + "\" x2=\"" + Fmt(px(x_max)) +
         "\" y2=\"" + Fmt(py(y_lo)) + "\" stroke=\"black\"/><line x1=\"" + Fmt(L) + "\" y1=\"" +
         Fmt(py(y_lo)) + "\" x2=\"" + Fmt(L) + "\" y2=\"" + Fmt(py(y_max)) + "\" stroke=\"black\"/>";
  for (double y = 0; y <= y_max + 1e-9 * y_max; y += y_step) {
    out += "<line x1=\"" + Fmt(L) + "\" y1=\"" + Fmt(py(y)) + "\" x2=\"" + Fmt(px(x_max)) +
           "\" y2=\"" + Fmt(py(y)) + "\" stroke=\"#eee\"/><text class=\"ytick\" x=\"" +
           Fmt(L - 5) + "\" y=\"" + Fmt(py(y) + 4) + "\" font-size=\"10\" text-anchor=\"end\">" +
           TickText(y, y_step) + "</text>";
  }
  for (double x = 0; x <= x_max + 1e-9 * x_max; x += x_step) {
    out += "<text class=\"xtick\" x=\"" + Fmt(px(x)) + "\" y=\"" + Fmt(H - B + 14) +
           "\" font-size=\"10\" text-anchor=\"middle\">" + TickText(x, x_step) + "</text>";
  }
  out += "<text x=\"" + Fmt((L + W - R) / 2) + "\" y=\"" + Fmt(H - 8) +
         "\" font-size=\"11\" text-anchor=\"middle\">" + HtmlEscape(x_label) + "</text>";
  out += "<text x=\"12\" y=\"" + Fmt((T + H - B) / 2) +
         "\" font-size=\"11\" transform=\"rotate(-90 12 " + Fmt((T + H - B) / 2) +
         ")\" text-anchor=\"middle\">" + HtmlEscape(y_label) + "</text>";
  for (size_t i = 0; i < series.size(); ++i) {
    const char* colour = kColours[i % 8];
    std::string pts;
    for (const auto& [x, y] : series[i].points) pts += Fmt(px(x)) + "," + Fmt(py(y)) + " ";
    out += "<polyline fill=\"none\" stroke=\"" + std::string(colour) + "\" stroke-width=\"2\"" +
           (i % 2 ? " stroke-dasharray=\"5,3\"" : "") + " points=\"" + pts + "\"/>";
    out += "<line x1=\"" + Fmt(W - R + 8) + "\" y1=\"" + Fmt(T + 14 * (i + 1) - 4) + "\" x2=\"" +
           Fmt(W - R + 24) + "\" y2=\"" + Fmt(T + 14 * (i + 1) - 4) + "\" stroke=\"" + colour +
           "\" stroke-width=\"2\"" + (i % 2 ? " stroke-dasharray=\"5,3\"" : "") +
           "/><text class=\"legend\" x=\"" + Fmt(W - R + 28) + "\" y=\"" +
           Fmt(T + 14 * (i + 1)) + "\" font-size=\"11\" fill=\"" + colour + "\">" +
           HtmlEscape(series[i].name) + "</text>";
  }
  return out + "</svg>\n";
}

// Grouped bars: one group per category, one bar per series.
std::string BarPlot(const std::string& title, const std::vector<std::string>& categories,
                    const std::vector<Series>& series) {
  std::vector<Series> as_lines;  // reuse the axes: bars drawn as rects over the same scale
  const double W = 520, H = 300, L = 55, T = 30, B = 60;
  double y_max = 0;
  for (const Series& s : series) {
    for (const auto& p : s.points) y_max = std::max(y_max, p.second);
  }
  if (!(y_max > 0)) y_max = 1;
  const double y_step = TickStep(y_max);
  y_max = std::ceil(y_max / y_step - 1e-9) * y_step;
  const double slot = (W - L - 20) / std::max<size_t>(1, categories.size());
  const double bar = slot * 0.8 / std::max<size_t>(1, series.size());
  auto py = [&](double y) { return H - B - (H - T - B) * y / y_max; };
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Fmt(W, 0) +
                    "\" height=\"" + Fmt(H, 0) + "\" role=\"img\"><title>" + HtmlEscape(title) +
                    "</title><text x=\"" + Fmt(L, 0) + "\" y=\"18\" font-size=\"14\">" +
                    HtmlEscape(title) + "</text>";
  out += "<line x1=\"" + Fmt(L) + "\" y1=\"" + Fmt(py(0)) + "\" x2=\"" + Fmt(W - 20) + "\" y2=\"" +
         Fmt(py(0)) + "\" stroke=\"black\"/>";
  for (double y = 0; y <= y_max + 1e-9 * y_max; y += y_step) {
    out += "<text class=\"ytick\" x=\"" + Fmt(L - 5) + "\" y=\"" + Fmt(py(y) + 4) +
           "\" font-size=\"10\" text-anchor=\"end\">" + TickText(y, y_step) + "</text>";
  }
  for (size_t c = 0; c < categories.size(); ++c) {
    for (size_t s = 0; s < series.size(); ++s) {
      const double v = c < series[s].points.size() ? series[s].points[c].second : 0;
      const double x = L + slot * c + slot * 0.1 + bar * s;
      // A bar at zero still shows, as a thin line on the axis.
      const double h = std::max(2.0, py(0) - py(v));
      out += "<rect x=\"" + Fmt(x) + "\" y=\"" + Fmt(py(0) - h) + "\" width=\"" + Fmt(bar) +
             "\" height=\"" + Fmt(h) + "\" fill=\"" + kColours[s % 8] + "\"><title>" +
             HtmlEscape(series[s].name + " " + categories[c] + ": " + Fmt(v)) + "</title></rect>";
    }
    out += "<text x=\"" + Fmt(L + slot * (c + 0.5)) + "\" y=\"" + Fmt(H - B + 14) +
           "\" font-size=\"10\" text-anchor=\"middle\">" + HtmlEscape(categories[c]) + "</text>";
  }
  for (size_t s = 0; s < series.size(); ++s) {
    out += "<text x=\"" + Fmt(L + 110 * s) + "\" y=\"" + Fmt(H - 12) +
           "\" font-size=\"11\" fill=\"" + kColours[s % 8] + "\">" + HtmlEscape(series[s].name) +
           "</text>";
  }
  return out + "</svg>\n";
}

// One agent's path on the trajectory panel.
struct TrajectoryLayer {
  std::string name, colour;
  std::vector<Vec3> path;   // dense, from the start
  std::vector<Vec3> nodes;  // decision nodes, numbered from 0 as on the map image
  bool called_stop = false;
};

// The top-down trajectory: navmesh polygons, the gt path, each goal with
// its success circle, the start, and per layer the agent's path, its
// numbered decision nodes and where it stopped (or ended without STOP).
std::string TrajectorySvg(const std::vector<std::vector<Vec3>>& floor, const std::vector<Vec3>& gt,
                          const std::vector<std::pair<Vec3, double>>& goals,
                          const std::vector<TrajectoryLayer>& layers) {
  double x0 = INFINITY, x1 = -INFINITY, z0 = INFINITY, z1 = -INFINITY;
  auto grow = [&](const Vec3& p, double r) {
    x0 = std::min(x0, p[0] - r);
    x1 = std::max(x1, p[0] + r);
    z0 = std::min(z0, p[2] - r);
    z1 = std::max(z1, p[2] + r);
  };
  for (const Vec3& p : gt) grow(p, 0);
  for (const auto& [g, r] : goals) grow(g, r);
  for (const TrajectoryLayer& l : layers) {
    for (const Vec3& p : l.path) grow(p, 0);
  }
  if (!std::isfinite(x0)) return "<p>no trajectory</p>";
  x0 -= 1, x1 += 1, z0 -= 1, z1 += 1;  // some floor around the paths
  const double S = 480, scale = S / std::max(x1 - x0, z1 - z0);
  auto X = [&](const Vec3& p) { return Fmt((p[0] - x0) * scale); };
  auto Z = [&](const Vec3& p) { return Fmt((p[2] - z0) * scale); };
  auto pt = [&](const Vec3& p) { return X(p) + "," + Z(p); };
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"trajectory\" width=\"" +
                    Fmt(S, 0) + "\" height=\"" + Fmt(S, 0) +
                    "\" role=\"img\"><title>top-down trajectory</title>"
                    "<rect width=\"100%\" height=\"100%\" fill=\"#fafafa\"/>";
  for (const auto& poly : floor) {
    bool inside = false;
    for (const Vec3& p : poly) inside |= p[0] >= x0 && p[0] <= x1 && p[2] >= z0 && p[2] <= z1;
    if (!inside) continue;
    std::string pts;
    for (const Vec3& p : poly) pts += pt(p) + " ";
    out += "<polygon points=\"" + pts + "\" fill=\"#e0e0e0\" stroke=\"#c8c8c8\"/>";
  }
  auto line = [&](const std::vector<Vec3>& ps, const std::string& colour, const char* dash) {
    std::string pts;
    for (const Vec3& p : ps) pts += pt(p) + " ";
    return "<polyline fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"3\"" + dash +
           " points=\"" + pts + "\"/>";
  };
  for (const auto& [g, r] : goals) {
    out += "<circle class=\"goal-radius\" cx=\"" + X(g) + "\" cy=\"" + Z(g) + "\" r=\"" +
           Fmt(r * scale) +
           "\" fill=\"#2ca02c\" fill-opacity=\"0.08\" stroke=\"#2ca02c\" "
           "stroke-dasharray=\"4,3\"><title>goal: success within " +
           Fmt(r, 1) + " m</title></circle><path class=\"goal\" d=\"M" + X(g) + " " + Z(g) +
           " m-7 0 l7 -7 l7 7 l-7 7 z\" fill=\"#2ca02c\"><title>goal</title></path>";
  }
  out += line(gt, "#2ca02c", " stroke-dasharray=\"6,4\"");
  int y_legend = 16;
  std::string legend = "<text x=\"8\" y=\"16\" font-size=\"11\" fill=\"#2ca02c\">ground truth, "
                       "goal and its success circle</text>";
  for (const TrajectoryLayer& l : layers) {
    if (l.path.empty()) continue;
    out += line(l.path, l.colour, "");
    for (size_t i = 0; i < l.nodes.size(); ++i) {
      out += "<circle class=\"node\" cx=\"" + X(l.nodes[i]) + "\" cy=\"" + Z(l.nodes[i]) +
             "\" r=\"7\" fill=\"" + l.colour + "\"/><text x=\"" + X(l.nodes[i]) + "\" y=\"" +
             Fmt((l.nodes[i][2] - z0) * scale + 3) +
             "\" font-size=\"9\" fill=\"white\" text-anchor=\"middle\">" + std::to_string(i) +
             "</text>";
    }
    const Vec3& end = l.path.back();
    out += "<rect class=\"end\" x=\"" + Fmt((end[0] - x0) * scale - 6) + "\" y=\"" +
           Fmt((end[2] - z0) * scale - 6) + "\" width=\"12\" height=\"12\" fill=\"" +
           (l.called_stop ? std::string("black") : std::string("white")) + "\" stroke=\"" +
           l.colour + "\" stroke-width=\"2\"><title>" +
           (l.called_stop ? "stopped here" : "ended here without STOP") + "</title></rect>";
    y_legend += 14;
    legend += "<text x=\"8\" y=\"" + std::to_string(y_legend) + "\" font-size=\"11\" fill=\"" +
              l.colour + "\">" + HtmlEscape(l.name) + "</text>";
  }
  if (!layers.empty() && !layers[0].path.empty()) {
    const Vec3& s = layers[0].path.front();
    out += "<circle class=\"start\" cx=\"" + X(s) + "\" cy=\"" + Z(s) +
           "\" r=\"5\" fill=\"white\" stroke=\"black\" stroke-width=\"2\"><title>start</title>"
           "</circle>";
  }
  legend += "<text x=\"8\" y=\"" + std::to_string(y_legend + 14) +
            "\" font-size=\"11\">o start, numbered decision nodes, square: stop (filled) or end</text>";
  return out + legend + "</svg>\n";
}

Vec3 Position(const Json& pose) { return pose.value("position", Vec3(Vec3::Zero())); }

// The scene of the episode pages being written, loaded once for all its
// episodes (they come grouped by scene): the session, one renderer over it,
// its floor plan; or why it could not be loaded.
struct Scenes {
  render::RenderOptions render;  // the run's own: headlight, depth range
  std::unique_ptr<store::Dataset> dataset;
  std::string dataset_error;
  struct Loaded {
    std::string scene_id, error;
    std::unique_ptr<sim::SceneSession> session;
    std::unique_ptr<render::Renderer> renderer;
    std::vector<std::vector<Vec3>> floor;  // navmesh polygons
  } current;
  const Loaded& Get(const std::string& scene) {
    if (current.scene_id == scene) return current;
    current.renderer.reset();  // before the scene it renders
    current = Loaded();
    current.scene_id = scene;
    if (!dataset) {
      current.error = dataset_error;
      return current;
    }
    auto s = sim::SceneSession::Open(dataset.get(), scene);
    if (!s.ok()) {
      current.error = s.status().message();
      return current;
    }
    current.session = std::move(s).value();
    if (current.session->has_navmesh())
      current.floor = current.session->navmesh().PolygonOutlines();
    current.renderer =
        std::make_unique<render::Renderer>(current.session->render_scene(), render);
    return current;
  }
};

// What redrawing a run's views needs of its stored config: its harness
// (rig, tools, image settings) and render options, read by the readers the
// run itself used, so the report cannot drift from what the model saw.
struct ViewConfig {
  agent::HarnessConfig harness;
  render::RenderOptions render;
};
Result<ViewConfig> ReadViewConfig(const Json& config, const std::string& origin) {
  ViewConfig v;
  ConfigReader sim_section(config.value("sim", Json::object()), origin, "sim");
  ASSIGN_OR_RETURN(sim::SimOptions sim_options, sim::SimOptions::FromConfig(&sim_section));
  ConfigReader harness(config.value("harness", Json::object()), origin, "harness");
  ASSIGN_OR_RETURN(v.harness, agent::HarnessConfig::FromConfig(sim_options, &harness));
  ConfigReader render(config.value("render", Json::object()), origin, "render");
  ASSIGN_OR_RETURN(v.render, render::RenderOptions::FromConfig(&render));
  return v;
}

std::string EpisodePageName(int64_t id) { return "episode-" + std::to_string(id) + ".html"; }

// What the pages of one run are written with.
struct PageContext {
  const HtmlReportOptions& o;
  OutputDir& out;
  std::string dir, label;
  const agent::HarnessConfig& views;  // the rig, tools, candidates and image settings
  store::ResponseCache* cache;  // may be null
  Scenes& scenes;
  const std::set<int64_t>& compare_ids;  // episodes with a side-by-side page
  int* images;
};

// How an episode ended, for the run's index.
enum class EndGroup { kSuccess, kStoppedShort, kOutOfSteps, kFailed, kNotDone };
const char* kEndGroupNames[] = {"success", "stopped short", "ran out of steps", "failed",
                                "not done"};

EndGroup EndGroupOf(const store::RunEpisode& e) {
  if (e.status == store::kEpisodeFailed) return EndGroup::kFailed;
  if (e.status != store::kEpisodeDone) return EndGroup::kNotDone;
  if (e.metrics.is_object() && e.metrics.value("success", 0.0) > 0) return EndGroup::kSuccess;
  return e.end_reason == "stop" ? EndGroup::kStoppedShort : EndGroup::kOutOfSteps;
}

struct IndexEntry {
  store::RunEpisode episode;
  int steps = 0;
};

double MetricOf(const store::RunEpisode& e, const char* key) {
  return e.metrics.is_object() ? e.metrics.value(key, NAN) : NAN;
}

// The run's episodes grouped by outcome, each group with its count, SR and NE.
std::string IndexByOutcome(const std::vector<IndexEntry>& entries) {
  std::string out;
  for (int g = 0; g < 5; ++g) {
    std::string rows;
    int n = 0;
    double sr = 0, ne = 0;
    for (const IndexEntry& x : entries) {
      const store::RunEpisode& e = x.episode;
      if (static_cast<int>(EndGroupOf(e)) != g) continue;
      ++n;
      sr += std::isfinite(MetricOf(e, "success")) ? MetricOf(e, "success") : 0;
      ne += MetricOf(e, "distance_to_goal");
      rows += "<tr><th><a href=\"" + EpisodePageName(e.episode_id) + "\">" +
              std::to_string(e.episode_id) + "</a></th><td>" +
              HtmlEscape(e.status == store::kEpisodeDone ? e.end_reason : e.status) + "</td><td>" +
              Fmt(MetricOf(e, "success"), 0) + "</td><td>" + Fmt(MetricOf(e, "spl")) + "</td><td>" +
              Fmt(MetricOf(e, "distance_to_goal")) + "</td><td>" + std::to_string(x.steps) +
              "</td></tr>";
    }
    if (n == 0) continue;
    out += "<h2 class=\"outcome\">" + std::string(kEndGroupNames[g]) + ": " + std::to_string(n) +
           " episodes (SR " + Fmt(100 * sr / n, 1) + "%, NE " + Fmt(ne / n) +
           " m)</h2><table><thead><tr><th>episode</th><th>end</th><th>SR</th><th>SPL</th>"
           "<th>NE</th><th>steps</th></tr></thead><tbody>" +
           rows + "</tbody></table>";
  }
  return out;
}

// A marker the report draws over a view: never into the model's images.
struct ViewMark {
  double x = 0, y = 0;  // the pixel's centre
  std::string colour, label, title;
  bool ring = false;  // a ring around the point (the chosen candidate)
};

const char* kQueryColour = "#ffd400";
const char* kExecuteColour = "#00c000";
const char* kReselectColour = "#e00000";

double PixelCentre(double t, int size) {
  return std::clamp(std::floor(t * size), 0.0, size - 1.0) + 0.5;
}

// The step's query_depth points (numbered, with the depth returned), its
// move_to pixels (green executed, red Reselect with the reason) and the
// chosen candidate, per view, in drawing order.
std::vector<std::vector<ViewMark>> MarksOfStep(const store::StepRecord& s, const render::Rig& rig,
                                               const std::vector<agent::Candidate>& candidates) {
  std::vector<std::vector<ViewMark>> marks(rig.views);
  const int W = rig.camera.width, H = rig.camera.height;
  auto place = [&](const Json& p, ViewMark m) {
    if (!p.is_object() || !p.value("view", Json()).is_number() || !p.value("u", Json()).is_number() ||
        !p.value("v", Json()).is_number())
      return;
    const int view = static_cast<int>(p["view"].get<double>());
    if (view < 0 || view >= rig.views) return;
    m.x = PixelCentre(p["u"].get<double>(), W);
    m.y = PixelCentre(p["v"].get<double>(), H);
    marks[view].push_back(m);
  };
  int number = 0;
  std::vector<std::pair<Json, ViewMark>> moves;  // drawn after every query point
  for (const Json& c : s.tool_calls) {
    const std::string name = c.value("name", "");
    const Json& result = c.value("result", Json::object());
    if (name == "query_depth") {
      for (const Json& p : result.value("points", Json::array())) {
        if (!p.is_object() || !p.contains("depth_m")) continue;
        ++number;
        ViewMark m;
        m.colour = kQueryColour;
        m.label = std::to_string(number) + ": " + Fmt(p.value("depth_m", NAN)) + " m" +
                  (p.value("clipped", false) ? "+" : "");
        m.title = "query " + std::to_string(number) + ": depth " + Fmt(p.value("depth_m", NAN)) + " m";
        place(p, m);
      }
    } else if (name == "move_to") {
      ViewMark m;
      const bool executed = result.value("action", "") == "execute";
      m.colour = executed ? kExecuteColour : kReselectColour;
      m.label = executed ? "move" : "reselect: " + result.value("reason", std::string("?"));
      m.title = executed ? "move_to executed: theta " + Fmt(result.value("theta_deg", NAN), 1) +
                               " deg, rho " + Fmt(result.value("rho_m", NAN)) + " m"
                         : "move_to Reselect: " + result.value("reason", std::string("?"));
      moves.emplace_back(c.value("arguments", Json()), m);
    } else if (name == "move_to_candidate") {
      const Json& args = c.value("arguments", Json());
      const int64_t id = args.is_object() && args.value("candidate", Json()).is_number_integer()
                             ? args["candidate"].get<int64_t>()
                             : -1;
      if (id < 0 || id >= static_cast<int64_t>(candidates.size())) continue;
      const agent::Candidate& k = candidates[id];
      ViewMark m;
      m.colour = kExecuteColour;
      m.ring = true;
      m.label = "chosen " + std::to_string(id);
      m.title = "candidate " + std::to_string(id) + " chosen";
      moves.emplace_back(Json{{"view", k.view}, {"u", k.u}, {"v", k.v}}, m);
    }
  }
  for (const auto& [p, m] : moves) place(p, m);
  return marks;
}

// A view as inline SVG: the image the model saw, the markers over it
// (sized in display pixels), with their labels when `labels` (the
// full-size page; thumbnails keep them as tooltips). Labels go first and
// the discs after, so every disc's centre shows its own colour (the last
// drawn on top).
std::string ViewSvg(const std::string& src, const render::Rig& rig, double display_w,
                    const std::vector<ViewMark>& marks, const std::string& alt, bool labels) {
  const int W = rig.camera.width, H = rig.camera.height;
  const double unit = W / display_w;  // view pixels per display pixel
  const double r = 4 * unit, font = 11 * unit;
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"view\" width=\"" +
                    Fmt(display_w, 0) + "\" height=\"" + Fmt(display_w * H / W, 0) +
                    "\" viewBox=\"0 0 " + std::to_string(W) + " " + std::to_string(H) +
                    "\" role=\"img\"><title>" + HtmlEscape(alt) + "</title><image href=\"" +
                    HtmlEscape(src) + "\" x=\"0\" y=\"0\" width=\"" + std::to_string(W) +
                    "\" height=\"" + std::to_string(H) + "\"/>";
  for (const ViewMark& m : marks) {
    if (!labels) break;
    out += "<text x=\"" + Fmt(m.x + r + 2 * unit, 1) + "\" y=\"" + Fmt(m.y - r, 1) +
           "\" font-size=\"" + Fmt(font, 1) + "\" fill=\"white\" stroke=\"black\" stroke-width=\"" +
           Fmt(2 * unit, 2) + "\" paint-order=\"stroke\">" + HtmlEscape(m.label) + "</text>";
  }
  for (const ViewMark& m : marks) {
    if (m.ring) {
      out += "<circle cx=\"" + Fmt(m.x, 1) + "\" cy=\"" + Fmt(m.y, 1) + "\" r=\"" + Fmt(2.5 * r, 1) +
             "\" fill=\"none\" stroke=\"" + m.colour + "\" stroke-width=\"" + Fmt(2 * unit, 1) +
             "\"/>";
    }
    out += "<circle class=\"mark\" cx=\"" + Fmt(m.x, 1) + "\" cy=\"" + Fmt(m.y, 1) + "\" r=\"" +
           Fmt(r, 1) + "\" fill=\"" + m.colour + "\" stroke=\"black\" stroke-width=\"" +
           Fmt(unit, 2) + "\"><title>" + HtmlEscape(m.title) + "</title></circle>";
  }
  return out + "</svg>";
}

// Readable tables of a step's tool calls: the depth queries point by
// point, the moves with their outcome, the rest; the raw JSON behind a
// <details>.
std::string ToolTables(const store::StepRecord& s) {
  std::string depth, moves, other;
  int number = 0;
  for (const Json& c : s.tool_calls) {
    const std::string name = c.value("name", ""), status = c.value("status", "");
    const Json& result = c.value("result", Json::object());
    const Json& args = c.value("arguments", Json());
    const std::string turn = std::to_string(c.value("turn", 0));
    if (name == "query_depth" && result.is_object() && result.contains("points")) {
      for (const Json& p : result["points"]) {
        if (!p.is_object()) continue;
        if (p.contains("error")) {
          depth += "<tr><td>" + turn + "</td><td colspan=\"9\" class=\"note\">" +
                   HtmlEscape(p.value("error", std::string())) + "</td></tr>";
          continue;
        }
        ++number;
        const Json& pv = p.value("preview", Json());
        std::string preview = "-";
        if (pv.is_object()) {
          preview = pv.value("action", "") == "execute"
                        ? Fmt(pv.value("theta_deg", NAN), 1) + "&deg; / " +
                              Fmt(pv.value("rho_m", NAN)) + " m"
                        : "reselect: " + HtmlEscape(pv.value("reason", std::string("?")));
        }
        depth += "<tr><td>" + turn + "</td><th>" + std::to_string(number) + "</th><td>" +
                 Fmt(p.value("view", NAN), 0) + "</td><td>" + Fmt(p.value("u", NAN), 3) +
                 "</td><td>" + Fmt(p.value("v", NAN), 3) + "</td><td>" +
                 Fmt(p.value("depth_m", NAN)) + (p.value("clipped", false) ? " (clipped)" : "") +
                 "</td><td>" + Fmt(p.value("min_m", NAN)) + "</td><td>" + Fmt(p.value("mean_m", NAN)) +
                 "</td><td>" + Fmt(p.value("median_m", NAN)) + "</td><td>" + preview + "</td></tr>";
      }
    } else if (name == "move_to" || name == "move_to_candidate") {
      std::string target = name == "move_to_candidate"
                               ? "candidate " + HtmlEscape(args.value("candidate", Json()).dump())
                               : "view " + Fmt(args.is_object() ? args.value("view", NAN) : NAN, 0) +
                                     ", (" + Fmt(args.is_object() ? args.value("u", NAN) : NAN, 3) +
                                     ", " + Fmt(args.is_object() ? args.value("v", NAN) : NAN, 3) + ")";
      std::string outcome;
      if (status == "invalid") {
        outcome = "invalid: " + HtmlEscape(result.value("error", result.dump()));
      } else if (result.value("action", "") == "execute") {
        outcome = "executed: turn " + Fmt(result.value("theta_deg", NAN), 1) + "&deg;, walk " +
                  Fmt(result.value("rho_m", NAN)) + " m";
      } else {
        outcome = "Reselect: " + HtmlEscape(result.value("reason", std::string("?")));
      }
      moves += "<tr><td>" + turn + "</td><th>" + HtmlEscape(name) + "</th><td>" + target +
               "</td><td>" + outcome + "</td></tr>";
    } else {
      std::string what = result.is_object() && result.contains("result") && result["result"].is_string()
                             ? result["result"].get<std::string>()
                             : result.is_object() && result.contains("error") ? result.value("error", std::string())
                                                                              : result.dump();
      other += "<tr><td>" + turn + "</td><th>" + HtmlEscape(name.empty() ? "(unnamed)" : name) +
               "</th><td>" + HtmlEscape(args.dump()) + "</td><td>" + HtmlEscape(status) + "</td><td>" +
               HtmlEscape(what) + "</td></tr>";
    }
  }
  std::string out;
  if (!depth.empty()) {
    out += "<table class=\"depth\"><thead><tr><th>turn</th><th>#</th><th>view</th><th>u</th>"
           "<th>v</th><th>depth (m)</th><th>min</th><th>mean</th><th>median</th>"
           "<th>preview &theta;&#770; / &rho;&#770;</th></tr></thead><tbody>" +
           depth + "</tbody></table>";
  }
  if (!moves.empty()) {
    out += "<table class=\"moves\"><thead><tr><th>turn</th><th>tool</th><th>target</th>"
           "<th>outcome</th></tr></thead><tbody>" +
           moves + "</tbody></table>";
  }
  if (!other.empty()) {
    out += "<table class=\"calls\"><thead><tr><th>turn</th><th>tool</th><th>arguments</th>"
           "<th>status</th><th>result</th></tr></thead><tbody>" +
           other + "</tbody></table>";
  }
  return out + "<details><summary>raw tool calls (JSON)</summary><pre>" +
         HtmlEscape(s.tool_calls.dump(1)) + "</pre></details>";
}

// The model's text per turn of a step, from the cache when it has the answer.
std::string ModelText(store::ResponseCache* cache, const store::StepRecord& s) {
  std::string out;
  for (const Json& v : s.vlm_calls) {
    const std::string key = v.value("cache_key", "");
    if (!cache || key.empty()) continue;
    auto hit = cache->Get(key, /*peek=*/true);
    if (!hit.ok() || !*hit) continue;
    Json m = Json::parse((*hit)->response, nullptr, false);
    if (!m.is_object() || !m.contains("content") || !m["content"].is_string()) continue;
    const std::string text = m["content"].get<std::string>();
    if (text.empty()) continue;
    out += "<p><b>Model, turn " + std::to_string(v.value("turn", 0)) + ":</b></p><pre>" +
           HtmlEscape(text) + "</pre>";
  }
  return out;
}

std::vector<std::pair<Vec3, double>> GoalsOf(const Json& info, const std::vector<Vec3>& gt) {
  std::vector<std::pair<Vec3, double>> goals;
  for (const Json& g : info.value("goals", Json::array())) {
    if (g.is_object() && g.contains("position")) {
      goals.emplace_back(g["position"].get<Vec3>(), g.value("radius", 3.0));
    }
  }
  if (goals.empty() && !gt.empty()) goals.emplace_back(gt.back(), 3.0);  // older stores
  return goals;
}

TrajectoryLayer LayerOf(const store::RunEpisode& e, const std::vector<store::StepRecord>& steps,
                        const std::string& name, const std::string& colour) {
  TrajectoryLayer l{name, colour, {e.info.value("start", Vec3(Vec3::Zero()))}, {}, false};
  for (const auto& s : steps) {
    l.nodes.push_back(Position(s.pose_before));
    for (const Json& q : s.path) l.path.push_back({q[0].get<double>(), q[1].get<double>(), q[2].get<double>()});
  }
  l.called_stop = e.metrics.is_object() && e.metrics.value("called_stop", false);
  if (!e.metrics.is_object() || !e.metrics.contains("called_stop")) l.called_stop = e.end_reason == "stop";
  return l;
}

// One decision step: its views with the markers (each also as a page of
// its own at full size), the map image, the model's text, the tool tables.
Result<std::string> StepSection(PageContext* ctx, const store::RunEpisode& e,
                                const store::StepRecord& s, size_t k, const std::vector<Vec3>& nodes,
                                const std::vector<Vec3>& dense) {
  std::string p = "<details" + std::string(k == 0 ? " open" : "") + " id=\"s" +
                  std::to_string(s.step) + "\"><summary>Decision step " + std::to_string(s.step) +
                  "</summary>";
  static const Scenes::Loaded kNone;
  const Scenes::Loaded& scene = ctx->o.images ? ctx->scenes.Get(e.scene_id) : kNone;
  if (render::Renderer* renderer = scene.renderer.get()) {
    Pose pose{Position(s.pose_before), s.pose_before.value("yaw", 0.0)};
    const render::Rig& rig = ctx->views.rig();
    render::Observation obs = renderer->Render(rig, pose);
    std::vector<std::vector<agent::Marker>> markers(obs.views.size());
    std::vector<agent::Candidate> candidates;
    if (ctx->views.with_candidates()) {
      agent::BodyPoints body;
      body.Build(obs, rig, ctx->views.tools);
      candidates =
          agent::ProposeCandidates(obs, rig, body, ctx->views.tools, ctx->views.candidates);
      markers = agent::CandidateMarkers(candidates, static_cast<int>(obs.views.size()));
    }
    const auto marks = MarksOfStep(s, rig, candidates);
    p += "<div class=\"views\">";
    for (size_t v = 0; v < obs.views.size(); ++v) {
      auto jpeg = agent::EncodeJpeg(obs.views[v], ctx->views.jpeg_quality, markers[v]);
      if (!jpeg.ok()) continue;
      const std::string base = "ep" + std::to_string(e.episode_id) + "_s" + std::to_string(s.step) +
                               "_v" + std::to_string(v);
      RETURN_IF_ERROR(ctx->out.Write(ctx->dir + "/img/" + base + ".jpg", *jpeg));
      ++*ctx->images;
      const std::string alt = "view " + std::to_string(v) + " of decision step " +
                              std::to_string(s.step);
      // The view at full size, on a page of its own (margin 0: pixel (x, y)
      // of the view is pixel (x, y) of the page).
      RETURN_IF_ERROR(ctx->out.Write(
          ctx->dir + "/img/" + base + ".html",
          "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" +
              HtmlEscape(alt) + "</title><style>html,body{margin:0;padding:0;overflow:hidden}"
              "svg{display:block}</style></head><body>" +
              ViewSvg(base + ".jpg", rig, rig.camera.width, marks[v], alt, true) +
              "</body></html>\n"));
      p += "<a href=\"img/" + base + ".html\">" +
           ViewSvg("img/" + base + ".jpg", rig, 192, marks[v], alt, false) + "</a>";
    }
    std::vector<Vec3> step_nodes(nodes.begin(), nodes.begin() + k + 1);
    agent::MapImageOptions mo;
    mo.size_px = ctx->views.map_size_px;
    auto map = agent::DrawMapImage({step_nodes, dense, pose}, mo);
    if (map.ok()) {
      const std::string name = "img/ep" + std::to_string(e.episode_id) + "_s" +
                               std::to_string(s.step) + "_map.png";
      RETURN_IF_ERROR(ctx->out.Write(ctx->dir + "/" + name, *map));
      ++*ctx->images;
      p += "<img src=\"" + name + "\" width=\"192\" alt=\"map image\">";
    }
    p += "</div><p class=\"note\">Markers (drawn for this report only, not sent to the model): "
         "yellow numbered discs are depth queries with the depth returned (+: clipped), green a "
         "move_to that executed (a ring: the chosen candidate), red a move_to answered Reselect "
         "with its reason. Click a view for it at full size.</p>";
  }
  p += ModelText(ctx->cache, s) + ToolTables(s) + "</details>";
  return p;
}

Result<std::string> EpisodePage(PageContext* ctx, const store::RunEpisode& e,
                                const std::vector<store::StepRecord>& steps, int64_t prev,
                                int64_t next) {
  std::string nav = "<p class=\"nav\"><a href=\"index.html\">" + HtmlEscape(ctx->label) + "</a>";
  if (prev >= 0) nav += " | <a rel=\"prev\" href=\"" + EpisodePageName(prev) + "\">&larr; episode " + std::to_string(prev) + "</a>";
  if (next >= 0) nav += " | <a rel=\"next\" href=\"" + EpisodePageName(next) + "\">episode " + std::to_string(next) + " &rarr;</a>";
  if (ctx->compare_ids.count(e.episode_id)) {
    nav += " | <a href=\"../compare/" + EpisodePageName(e.episode_id) + "\">all runs side by side</a>";
  }
  nav += "</p>";
  const std::string instruction = e.info.value("instruction", "");
  std::string p = nav + "<h1>Episode " + std::to_string(e.episode_id) + "</h1><p>Scene " +
                  HtmlEscape(e.scene_id) + "; " + HtmlEscape(e.status) +
                  (e.end_reason.empty() ? "" : ", " + HtmlEscape(e.end_reason)) +
                  "</p><h2>Instruction</h2><p class=\"instruction\">" + HtmlEscape(instruction) + "</p>";
  if (!e.error.empty()) p += "<p class=\"note\">Error: " + HtmlEscape(e.error) + "</p>";
  p += "<h2>Metrics</h2><table><tbody>";
  if (e.metrics.is_object()) {
    for (const char* key : {"distance_to_goal", "success", "oracle_success", "spl", "ndtw", "sdtw",
                            "path_length", "steps_taken", "collisions"}) {
      const Json& v = e.metrics.value(key, Json(nullptr));
      p += "<tr><th>" + std::string(key) + "</th><td>" +
           (v.is_number() ? Fmt(v.get<double>(), 3) : std::string("-")) + "</td></tr>";
    }
  }
  p += "</tbody></table>";
  std::vector<Vec3> gt;
  for (const Json& q : e.info.value("reference", Json::array())) gt.push_back(q.get<Vec3>());
  const TrajectoryLayer layer = LayerOf(e, steps, "agent", kColours[0]);
  static const Scenes::Loaded kNone;
  const Scenes::Loaded& scene = ctx->o.images ? ctx->scenes.Get(e.scene_id) : kNone;
  p += "<h2>Trajectory</h2>" + TrajectorySvg(scene.floor, gt, GoalsOf(e.info, gt), {layer});
  if (ctx->o.images && !scene.error.empty()) {
    p += "<p class=\"note\">Views not redrawn: " + HtmlEscape(scene.error) + "</p>";
  }
  std::vector<Vec3> dense = {layer.path.front()};
  for (size_t k = 0; k < steps.size(); ++k) {
    ASSIGN_OR_RETURN(std::string section, StepSection(ctx, e, steps[k], k, layer.nodes, dense));
    p += section;
    for (const Json& q : steps[k].path)
      dense.push_back({q[0].get<double>(), q[1].get<double>(), q[2].get<double>()});
  }
  return p + nav;
}

// A run's store, opened once for all its pages, and its episodes (in the
// store's order, and by id).
struct StoredRun {
  std::unique_ptr<store::RunStore> store;
  std::vector<store::RunEpisode> episodes;
  std::map<int64_t, size_t> by_id;
  const store::RunEpisode* Find(int64_t id) const {
    auto it = by_id.find(id);
    return it == by_id.end() ? nullptr : &episodes[it->second];
  }
};

Result<std::vector<StoredRun>> OpenRuns(const std::vector<report::RunReport>& runs) {
  std::vector<StoredRun> out;
  for (const auto& r : runs) {
    StoredRun s;
    ASSIGN_OR_RETURN(s.store, report::OpenRun(r.run_dir));
    ASSIGN_OR_RETURN(s.episodes, s.store->Episodes());
    for (size_t i = 0; i < s.episodes.size(); ++i) s.by_id[s.episodes[i].episode_id] = i;
    out.push_back(std::move(s));
  }
  return out;
}

// Episodes done by two or more of the runs: each gets a side-by-side page.
std::set<int64_t> SharedEpisodes(const std::vector<StoredRun>& runs) {
  std::map<int64_t, int> runs_of;
  for (const auto& r : runs) {
    for (const auto& e : r.episodes) {
      if (e.status == store::kEpisodeDone) ++runs_of[e.episode_id];
    }
  }
  std::set<int64_t> ids;
  for (const auto& [id, n] : runs_of) {
    if (n >= 2) ids.insert(id);
  }
  return ids;
}

// One run's column of a side-by-side page.
std::string CompareColumn(const store::RunEpisode& e, const std::vector<store::StepRecord>& steps,
                          const std::string& label, const std::string& colour, size_t ri) {
  std::string step_list;
  for (const auto& s : steps) {
    std::string calls;
    for (const Json& c : s.tool_calls) {
      calls += (calls.empty() ? "" : ", ") + c.value("name", std::string("?"));
    }
    step_list += "<li>" + HtmlEscape(calls) + "</li>";
  }
  return "<td style=\"vertical-align:top;text-align:left\"><h2 style=\"color:" + colour + "\">" +
         HtmlEscape(label) + "</h2><p>" + HtmlEscape(e.status) + ", " + HtmlEscape(e.end_reason) +
         "; SR " + Fmt(MetricOf(e, "success"), 0) + ", SPL " + Fmt(MetricOf(e, "spl")) + ", NE " +
         Fmt(MetricOf(e, "distance_to_goal")) + " m, " + std::to_string(steps.size()) +
         " steps</p><p><a href=\"../run" + std::to_string(ri) + "/" + EpisodePageName(e.episode_id) +
         "\">its episode page</a></p><ol start=\"0\">" + step_list + "</ol></td>";
}

// An episode run by several of the runs: each run's outcome side by side,
// their trajectories overlaid on one map.
Result<std::string> ComparePage(const std::vector<report::RunReport>& runs,
                                const std::vector<StoredRun>& stored, int64_t id, Scenes* scenes,
                                bool images) {
  std::string cols, instruction;
  std::vector<TrajectoryLayer> layers;
  std::vector<Vec3> gt;
  Json info;
  std::string scene_id;
  for (size_t ri = 0; ri < runs.size(); ++ri) {
    const store::RunEpisode* e = stored[ri].Find(id);
    if (!e) continue;
    ASSIGN_OR_RETURN(std::vector<store::StepRecord> steps, stored[ri].store->LoadSteps(id));
    const std::string label = runs[ri].Label(report::TableKind::kMain);
    const std::string colour = kColours[ri % 8];
    layers.push_back(LayerOf(*e, steps, label, colour));
    if (info.is_null()) {
      info = e->info;
      scene_id = e->scene_id;
      instruction = e->info.value("instruction", "");
      for (const Json& q : e->info.value("reference", Json::array())) gt.push_back(q.get<Vec3>());
    }
    cols += CompareColumn(*e, steps, label, colour, ri);
  }
  static const Scenes::Loaded kNone;
  const Scenes::Loaded& scene = images ? scenes->Get(scene_id) : kNone;
  return "<p><a href=\"../index.html\">all runs</a></p><h1>Episode " + std::to_string(id) +
         ", side by side</h1><p class=\"instruction\">" + HtmlEscape(instruction) + "</p>" +
         TrajectorySvg(scene.floor, gt, GoalsOf(info, gt), layers) +
         "<table class=\"side-by-side\"><tbody><tr>" + cols + "</tr></tbody></table>";
}

// How a run's views are redrawn, from its stored config (read by the
// readers the run used) and its dataset; what cannot be read becomes a note.
// A run whose model chose among numbered candidates saw them on its views:
// they are proposed again from the redrawn observation (the proposer is
// deterministic) and drawn the same way.
// Returns the run's harness settings (the defaults where they cannot be read).
agent::HarnessConfig ReadRunViews(const report::RunReport& run, const std::string& store_path,
                                  const std::string& label, Scenes* scenes, Json* notes) {
  agent::HarnessConfig v;
  auto read = ReadViewConfig(run.config, store_path);
  if (!read.ok()) {
    notes->push_back(label + ": views not redrawn: " + read.status().message());
  } else {
    v = std::move(read->harness);
    scenes->render = read->render;
  }
  auto ds = store::Dataset::Open(run.location.value("dataset", ""), false);
  if (ds.ok()) {
    scenes->dataset = std::move(ds).value();
  } else {
    scenes->dataset_error = ds.status().message();
    notes->push_back(label + ": views not redrawn: " + scenes->dataset_error);
  }
  return v;
}

// SR and SPL of the episodes finished within k decision steps, k = 1 ..;
// returns how many are done.
size_t StepSeries(const std::vector<store::RunEpisode>& episodes, const std::string& label,
                  std::vector<Series>* sr) {
  std::vector<std::pair<int, Json>> done;
  for (const auto& e : episodes) {
    if (e.status == store::kEpisodeDone && e.metrics.is_object()) {
      done.emplace_back(e.metrics.value("decision_steps", 0), e.metrics);
    }
  }
  int k_max = 1;
  for (const auto& [k, _] : done) k_max = std::max(k_max, k);
  Series s_sr{label + " SR", {}}, s_spl{label + " SPL", {}};
  for (int k = 1; k <= k_max; ++k) {
    double ok = 0, weighted = 0;
    for (const auto& [steps, m] : done) {
      if (steps <= k && m.value("success", 0.0) > 0) {
        ok += 1;
        weighted += m.value("spl", 0.0);
      }
    }
    const double n = std::max<size_t>(1, done.size());
    s_sr.points.push_back({double(k), ok / n});
    s_spl.points.push_back({double(k), weighted / n});
  }
  sr->push_back(s_sr);
  sr->push_back(s_spl);
  return done.size();
}

// A run's episode pages and its index grouped by outcome; returns each
// episode's cost, sorted.
Result<std::vector<double>> WriteRunPages(PageContext* ctx, store::RunStore* store,
                                          const std::vector<store::RunEpisode>& episodes,
                                          int* pages) {
  std::vector<double> costs;
  std::vector<IndexEntry> entries;
  int written = 0;
  for (size_t i = 0; i < episodes.size(); ++i) {
    const store::RunEpisode& e = episodes[i];
    ASSIGN_OR_RETURN(std::vector<store::StepRecord> steps, store->LoadSteps(e.episode_id));
    double episode_cost = 0;
    for (const auto& s : steps) {
      for (const Json& v : s.vlm_calls)
        episode_cost += v.value("usage", Json::object()).value("cost_usd", 0.0);
    }
    costs.push_back(episode_cost);
    entries.push_back({e, static_cast<int>(steps.size())});
    if (ctx->o.max_episode_pages > 0 && written >= ctx->o.max_episode_pages) continue;
    ++written;
    const int64_t prev = i > 0 ? episodes[i - 1].episode_id : -1;
    const int64_t next = i + 1 < episodes.size() ? episodes[i + 1].episode_id : -1;
    ASSIGN_OR_RETURN(std::string p, EpisodePage(ctx, e, steps, prev, next));
    RETURN_IF_ERROR(ctx->out.Write(ctx->dir + "/" + EpisodePageName(e.episode_id),
                                   Page("Episode " + std::to_string(e.episode_id), p)));
    ++*pages;
  }
  const std::string list = "<p><a href=\"../index.html\">all runs</a></p><h1>" +
                           HtmlEscape(ctx->label) + "</h1>" + IndexByOutcome(entries);
  RETURN_IF_ERROR(ctx->out.Write(ctx->dir + "/index.html", Page(ctx->label, list)));
  std::sort(costs.begin(), costs.end());
  return costs;
}

// The side-by-side pages; returns the index's section linking them.
Result<std::string> WriteComparePages(const std::vector<report::RunReport>& runs,
                                      const std::vector<StoredRun>& stored,
                                      const std::set<int64_t>& ids, const HtmlReportOptions& o,
                                      OutputDir* out, int* pages) {
  if (ids.empty()) return std::string();
  Scenes scenes;
  if (o.images) {
    auto ds = store::Dataset::Open(runs[0].location.value("dataset", ""), false);
    if (ds.ok()) {
      scenes.dataset = std::move(ds).value();
    } else {
      scenes.dataset_error = ds.status().message();
    }
  }
  std::string links;
  for (int64_t id : ids) {
    ASSIGN_OR_RETURN(std::string p, ComparePage(runs, stored, id, &scenes, o.images));
    RETURN_IF_ERROR(out->Write("compare/" + EpisodePageName(id),
                               Page("Episode " + std::to_string(id) + ", side by side", p)));
    ++*pages;
    links += " <a href=\"compare/" + EpisodePageName(id) + "\">" + std::to_string(id) + "</a>";
  }
  return "<h2>Episodes side by side</h2><p>" + std::to_string(ids.size()) +
         " episodes ran in more than one run:" + links + "</p>\n";
}

}  // namespace

Result<Json> WriteHtmlReport(const std::vector<report::RunReport>& runs,
                             const std::vector<report::Baseline>& baselines,
                             const HtmlReportOptions& o) {
  if (o.out_dir.empty()) return Status::InvalidArgument("the HTML report needs --out DIR");
  ASSIGN_OR_RETURN(OutputDir out, OutputDir::Open(o.out_dir));
  Json notes = Json::array();
  int pages = 0, images = 0;
  std::string body = "<h1>agnav report</h1>\n<ul>";
  std::vector<std::string> tool_names;
  for (const auto& r : runs) {
    const Json per_tool = r.tools.value("tools", Json::object());  // (a copy: keep it alive)
    for (const auto& [name, _] : per_tool.items()) {
      if (std::find(tool_names.begin(), tool_names.end(), name) == tool_names.end()) {
        tool_names.push_back(name);
      }
    }
  }
  ASSIGN_OR_RETURN(const std::vector<StoredRun> stored, OpenRuns(runs));
  const std::set<int64_t> compare_ids = SharedEpisodes(stored);
  std::vector<Series> sr, cost, tools_per_step;
  for (size_t ri = 0; ri < runs.size(); ++ri) {
    const report::RunReport& run = runs[ri];
    const std::string label = run.Label(report::TableKind::kMain);
    const std::string dir = "run" + std::to_string(ri);
    const std::string store_path = report::RunStorePath(run.run_dir);
    const std::vector<store::RunEpisode>& episodes = stored[ri].episodes;
    // The response cache, for the model's text.
    std::unique_ptr<store::ResponseCache> cache;
    const std::string cache_path =
        std::filesystem::path(store_path).parent_path().string() + "/responses.sqlite";
    if (std::filesystem::exists(cache_path)) {
      auto c = store::ResponseCache::Open(cache_path, false);
      if (c.ok()) cache = std::move(c).value();
    }
    Scenes scenes;
    const agent::HarnessConfig views =
        o.images ? ReadRunViews(run, store_path, label, &scenes, &notes) : agent::HarnessConfig();
    const size_t done = StepSeries(episodes, label, &sr);
    Series tps{label, {}};
    const Json per = run.tools.value("tools", Json::object());
    for (size_t t = 0; t < tool_names.size(); ++t) {
      tps.points.push_back(
          {double(t), per.contains(tool_names[t]) ? per[tool_names[t]].value("per_step", 0.0) : 0.0});
    }
    tools_per_step.push_back(tps);
    body += "<li>" + HtmlEscape(label) + " (" + HtmlEscape(run.run_dir) +
            "): " + std::to_string(done) + " of " + std::to_string(run.manifest) +
            " episodes done; <a href=\"" + dir + "/index.html\">episodes</a></li>";
    PageContext ctx{o, out, dir, label, views, cache.get(), scenes, compare_ids, &images};
    ASSIGN_OR_RETURN(std::vector<double> costs,
                     WriteRunPages(&ctx, stored[ri].store.get(), episodes, &pages));
    Series s_cost{label, {}};
    for (size_t i = 0; i < costs.size(); ++i) s_cost.points.push_back({double(i + 1), costs[i]});
    cost.push_back(s_cost);
  }
  body += "</ul>\n";
  ASSIGN_OR_RETURN(std::string side_by_side,
                   WriteComparePages(runs, stored, compare_ids, o, &out, &pages));
  body += side_by_side;
  for (report::TableKind k : {report::TableKind::kMain, report::TableKind::kAblation,
                              report::TableKind::kBackbone, report::TableKind::kTools}) {
    body += report::RenderTable(k, runs, baselines, report::TableFormat::kHtml, o.tables);
  }
  body += "<h2>Plots</h2>";
  body += LinePlot("SR and SPL within k decision steps", "decision steps k", "fraction", sr, 1.0);
  body += BarPlot("Tool calls per decision step", tool_names, tools_per_step);
  body += LinePlot("Cost per episode (sorted)", "episodes", "USD", cost);
  for (const Json& n : notes)
    body += "<p class=\"note\">" + HtmlEscape(n.get<std::string>()) + "</p>";
  const std::string index = out.PathOf("index.html");
  RETURN_IF_ERROR(out.Write("index.html", Page("agnav report", body)));
  RETURN_IF_ERROR(out.Finish());
  return Json{{"index", index}, {"pages", pages}, {"images", images}, {"notes", notes}};
}

}  // namespace agnav::review
