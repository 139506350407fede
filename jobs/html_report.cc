#include "jobs/html_report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>

#include "agent/harness.h"
#include "agent/images.h"
#include "base/file.h"
#include "jobs/output_dir.h"
#include "render/renderer.h"
#include "report/rescore.h"
#include "sim/scene_session.h"
#include "store/dataset.h"
#include "store/response_cache.h"
#include "store/run_store.h"

namespace agnav::jobs {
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
    "details{margin:0.5em 0}";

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

// A line plot as inline SVG; y from 0 to y_max (or the data's maximum).
std::string LinePlot(const std::string& title, const std::string& x_label,
                     const std::string& y_label, const std::vector<Series>& series,
                     double y_max = 0) {
  const double W = 520, H = 300, L = 55, R = 150, T = 30, B = 45;
  double x_max = 1;
  for (const Series& s : series) {
    for (const auto& [x, y] : s.points) {
      x_max = std::max(x_max, x);
      if (y_max <= 0 || !std::isfinite(y_max)) y_max = std::max(y_max, y);
    }
  }
  if (!(y_max > 0)) y_max = 1;
  auto px = [&](double x) { return L + (W - L - R) * x / x_max; };
  auto py = [&](double y) { return H - B - (H - T - B) * y / y_max; };
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Fmt(W, 0) +
                    "\" height=\"" + Fmt(H, 0) + "\" role=\"img\"><title>" + HtmlEscape(title) +
                    "</title><text x=\"" + Fmt(L, 0) + "\" y=\"18\" font-size=\"14\">" +
                    HtmlEscape(title) + "</text>";
  out += "<line x1=\"" + Fmt(L) + "\" y1=\"" + Fmt(py(0)) + "\" x2=\"" + Fmt(px(x_max)) +
         "\" y2=\"" + Fmt(py(0)) + "\" stroke=\"black\"/><line x1=\"" + Fmt(L) + "\" y1=\"" +
         Fmt(py(0)) + "\" x2=\"" + Fmt(L) + "\" y2=\"" + Fmt(py(y_max)) + "\" stroke=\"black\"/>";
  for (int k = 0; k <= 4; ++k) {
    const double y = y_max * k / 4;
    out += "<text x=\"" + Fmt(L - 5) + "\" y=\"" + Fmt(py(y) + 4) +
           "\" font-size=\"10\" text-anchor=\"end\">" + Fmt(y) + "</text>";
    const double x = x_max * k / 4;
    out += "<text x=\"" + Fmt(px(x)) + "\" y=\"" + Fmt(H - B + 14) +
           "\" font-size=\"10\" text-anchor=\"middle\">" + Fmt(x, 1) + "</text>";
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
    out += "<text x=\"" + Fmt(W - R + 8) + "\" y=\"" + Fmt(T + 14 * (i + 1)) +
           "\" font-size=\"11\" fill=\"" + colour + "\">" + HtmlEscape(series[i].name) + "</text>";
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
  const double slot = (W - L - 20) / std::max<size_t>(1, categories.size());
  const double bar = slot * 0.8 / std::max<size_t>(1, series.size());
  auto py = [&](double y) { return H - B - (H - T - B) * y / y_max; };
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Fmt(W, 0) +
                    "\" height=\"" + Fmt(H, 0) + "\" role=\"img\"><title>" + HtmlEscape(title) +
                    "</title><text x=\"" + Fmt(L, 0) + "\" y=\"18\" font-size=\"14\">" +
                    HtmlEscape(title) + "</text>";
  out += "<line x1=\"" + Fmt(L) + "\" y1=\"" + Fmt(py(0)) + "\" x2=\"" + Fmt(W - 20) + "\" y2=\"" +
         Fmt(py(0)) + "\" stroke=\"black\"/>";
  for (int k = 0; k <= 4; ++k) {
    out += "<text x=\"" + Fmt(L - 5) + "\" y=\"" + Fmt(py(y_max * k / 4) + 4) +
           "\" font-size=\"10\" text-anchor=\"end\">" + Fmt(y_max * k / 4) + "</text>";
  }
  for (size_t c = 0; c < categories.size(); ++c) {
    for (size_t s = 0; s < series.size(); ++s) {
      const double v = c < series[s].points.size() ? series[s].points[c].second : 0;
      const double x = L + slot * c + slot * 0.1 + bar * s;
      out += "<rect x=\"" + Fmt(x) + "\" y=\"" + Fmt(py(v)) + "\" width=\"" + Fmt(bar) +
             "\" height=\"" + Fmt(py(0) - py(v)) + "\" fill=\"" + kColours[s % 8] + "\"><title>" +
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

// The top-down trajectory: navmesh polygons, the gt path, the agent's path.
std::string TrajectorySvg(const std::vector<std::vector<Vec3>>& floor, const std::vector<Vec3>& gt,
                          const std::vector<Vec3>& path, const std::vector<Vec3>& nodes) {
  double x0 = INFINITY, x1 = -INFINITY, z0 = INFINITY, z1 = -INFINITY;
  auto grow = [&](const Vec3& p) {
    x0 = std::min(x0, p[0]);
    x1 = std::max(x1, p[0]);
    z0 = std::min(z0, p[2]);
    z1 = std::max(z1, p[2]);
  };
  for (const Vec3& p : gt) grow(p);
  for (const Vec3& p : path) grow(p);
  if (!std::isfinite(x0)) return "<p>no trajectory</p>";
  x0 -= 2, x1 += 2, z0 -= 2, z1 += 2;  // some floor around the paths
  const double S = 480, scale = S / std::max(x1 - x0, z1 - z0);
  auto pt = [&](const Vec3& p) {
    return Fmt((p[0] - x0) * scale) + "," + Fmt((p[2] - z0) * scale);
  };
  std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Fmt(S, 0) +
                    "\" height=\"" + Fmt(S, 0) +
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
  auto line = [&](const std::vector<Vec3>& ps, const char* colour, const char* dash) {
    std::string pts;
    for (const Vec3& p : ps) pts += pt(p) + " ";
    return "<polyline fill=\"none\" stroke=\"" + std::string(colour) + "\" stroke-width=\"3\"" +
           dash + " points=\"" + pts + "\"/>";
  };
  out += line(gt, "#2ca02c", " stroke-dasharray=\"6,4\"");
  out += line(path, "#1f77b4", "");
  for (size_t i = 0; i < nodes.size(); ++i) {
    out += "<circle cx=\"" + Fmt((nodes[i][0] - x0) * scale) + "\" cy=\"" +
           Fmt((nodes[i][2] - z0) * scale) + "\" r=\"7\" fill=\"#d62728\"/><text x=\"" +
           Fmt((nodes[i][0] - x0) * scale) + "\" y=\"" + Fmt((nodes[i][2] - z0) * scale + 4) +
           "\" font-size=\"9\" fill=\"white\" text-anchor=\"middle\">" + std::to_string(i) +
           "</text>";
  }
  out +=
      "<text x=\"8\" y=\"16\" font-size=\"11\" fill=\"#2ca02c\">ground truth</text>"
      "<text x=\"8\" y=\"30\" font-size=\"11\" fill=\"#1f77b4\">agent</text>";
  return out + "</svg>\n";
}

Vec3 Position(const Json& pose) { return pose.value("position", Vec3{}); }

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
  ConfigReader sim(config.value("sim", Json::object()), origin, "sim");
  ConfigReader harness(config.value("harness", Json::object()), origin, "harness");
  ASSIGN_OR_RETURN(v.harness, agent::HarnessConfig::FromConfig(&sim, &harness));
  ConfigReader render(config.value("render", Json::object()), origin, "render");
  ASSIGN_OR_RETURN(v.render, render::RenderOptions::FromConfig(&render));
  return v;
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
  // Per run: its episodes for the plots and its pages.
  std::vector<Series> sr, spl, cost;
  std::vector<std::string> tool_names;
  for (const auto& r : runs) {
    const Json per_tool = r.tools.value("tools", Json::object());  // (a copy: keep it alive)
    for (const auto& [name, _] : per_tool.items()) {
      if (std::find(tool_names.begin(), tool_names.end(), name) == tool_names.end()) {
        tool_names.push_back(name);
      }
    }
  }
  std::vector<Series> tools_per_step;
  for (size_t ri = 0; ri < runs.size(); ++ri) {
    const report::RunReport& run = runs[ri];
    const std::string label = run.Label(report::TableKind::kMain);
    const std::string dir = "run" + std::to_string(ri);
    const std::string store_path = report::RunStorePath(run.run_dir);
    ASSIGN_OR_RETURN(auto store, report::OpenRun(run.run_dir));
    ASSIGN_OR_RETURN(std::vector<store::RunEpisode> episodes, store->Episodes());
    // The response cache, for the model's text.
    std::unique_ptr<store::ResponseCache> cache;
    const std::string cache_path =
        std::filesystem::path(store_path).parent_path().string() + "/responses.sqlite";
    if (std::filesystem::exists(cache_path)) {
      auto c = store::ResponseCache::Open(cache_path, false);
      if (c.ok()) cache = std::move(c).value();
    }
    Scenes scenes;
    render::Rig rig;
    int jpeg_quality = 90, map_px = 384;
    // A run whose model chose among numbered candidates saw them on its
    // views: they are proposed again from the redrawn observation (the
    // proposer is deterministic) and drawn the same way.
    bool with_candidates = false;
    agent::ToolConfig tools;
    agent::CandidateOptions candidate_options;
    if (o.images) {
      // The run's stored config, read by the readers the run used.
      auto read = ReadViewConfig(run.config, store_path);
      if (!read.ok()) {
        notes.push_back(label + ": views not redrawn: " + read.status().message());
      } else {
        rig = read->harness.rig;
        jpeg_quality = read->harness.jpeg_quality;
        map_px = read->harness.map_size_px;
        with_candidates = read->harness.action == "candidates";
        tools = read->harness.tools;
        candidate_options = read->harness.candidates;
        scenes.render = read->render;
      }
      auto ds = store::Dataset::Open(run.location.value("dataset", ""), false);
      if (ds.ok()) {
        scenes.dataset = std::move(ds).value();
      } else {
        scenes.dataset_error = ds.status().message();
        notes.push_back(label + ": views not redrawn: " + scenes.dataset_error);
      }
    }
    // Plots: SR and SPL of episodes finished within k decision steps.
    std::vector<std::pair<int, Json>> done;
    for (const auto& e : episodes) {
      if (e.status == store::kEpisodeDone && e.metrics.is_object()) {
        done.emplace_back(e.metrics.value("decision_steps", 0), e.metrics);
      }
    }
    int k_max = 1;
    for (const auto& [k, _] : done) k_max = std::max(k_max, k);
    Series s_sr{label + " SR", {}}, s_spl{label + " SPL", {}}, s_cost{label, {}};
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
    sr.push_back(s_sr);
    sr.push_back(s_spl);
    Series tps{label, {}};
    for (size_t t = 0; t < tool_names.size(); ++t) {
      const Json per = run.tools.value("tools", Json::object());
      tps.points.push_back({double(t), per.contains(tool_names[t])
                                           ? per[tool_names[t]].value("per_step", 0.0)
                                           : 0.0});
    }
    tools_per_step.push_back(tps);
    body += "<li>" + HtmlEscape(label) + " (" + HtmlEscape(run.run_dir) +
            "): " + std::to_string(done.size()) + " of " + std::to_string(run.manifest) +
            " episodes done; <a href=\"" + dir + "/index.html\">episodes</a></li>";
    // Episode pages.
    std::string list =
        "<h1>" + HtmlEscape(label) +
        "</h1><table><thead><tr><th>episode</th>"
        "<th>end</th><th>SR</th><th>SPL</th><th>NE</th><th>steps</th></tr></thead><tbody>";
    std::vector<double> costs;
    int written = 0;
    for (const auto& e : episodes) {
      ASSIGN_OR_RETURN(std::vector<store::StepRecord> steps, store->LoadSteps(e.episode_id));
      double episode_cost = 0;
      for (const auto& s : steps) {
        for (const Json& v : s.vlm_calls)
          episode_cost += v.value("usage", Json::object()).value("cost_usd", 0.0);
      }
      costs.push_back(episode_cost);
      const std::string page = "episode-" + std::to_string(e.episode_id) + ".html";
      list += "<tr><th><a href=\"" + page + "\">" + std::to_string(e.episode_id) + "</a></th><td>" +
              HtmlEscape(e.status == store::kEpisodeDone ? e.end_reason : e.status) + "</td><td>" +
              Fmt(e.metrics.is_object() ? e.metrics.value("success", NAN) : NAN, 0) + "</td><td>" +
              Fmt(e.metrics.is_object() ? e.metrics.value("spl", NAN) : NAN) + "</td><td>" +
              Fmt(e.metrics.is_object() ? e.metrics.value("distance_to_goal", NAN) : NAN) +
              "</td><td>" + std::to_string(steps.size()) + "</td></tr>";
      if (o.max_episode_pages > 0 && written >= o.max_episode_pages) continue;
      ++written;
      const std::string instruction = e.info.value("instruction", "");
      std::string p =
          "<p><a href=\"index.html\">" + HtmlEscape(label) + "</a></p><h1>Episode " +
          std::to_string(e.episode_id) + "</h1><p>Scene " + HtmlEscape(e.scene_id) + "; " +
          HtmlEscape(e.status) + (e.end_reason.empty() ? "" : ", " + HtmlEscape(e.end_reason)) +
          "</p><h2>Instruction</h2><p class=\"instruction\">" + HtmlEscape(instruction) + "</p>";
      if (!e.error.empty()) p += "<p class=\"note\">Error: " + HtmlEscape(e.error) + "</p>";
      p += "<h2>Metrics</h2><table><tbody>";
      if (e.metrics.is_object()) {
        for (const char* key : {"distance_to_goal", "success", "oracle_success", "spl", "ndtw",
                                "sdtw", "path_length", "steps_taken", "collisions"}) {
          const Json& v = e.metrics.value(key, Json(nullptr));
          p += "<tr><th>" + std::string(key) + "</th><td>" +
               (v.is_number() ? Fmt(v.get<double>(), 3) : std::string("-")) + "</td></tr>";
        }
      }
      p += "</tbody></table>";
      // Trajectory.
      std::vector<Vec3> gt, path = {e.info.value("start", Vec3{})}, nodes;
      for (const Json& q : e.info.value("reference", Json::array())) gt.push_back(q.get<Vec3>());
      for (const auto& s : steps) {
        nodes.push_back(Position(s.pose_before));
        for (const Json& q : s.path) {
          path.push_back({q[0].get<double>(), q[1].get<double>(), q[2].get<double>()});
        }
      }
      static const Scenes::Loaded kNone;
      const Scenes::Loaded& scene = o.images ? scenes.Get(e.scene_id) : kNone;
      p += "<h2>Trajectory</h2>" + TrajectorySvg(scene.floor, gt, path, nodes);
      // Steps.
      render::Renderer* renderer = scene.renderer.get();
      if (o.images && !scene.error.empty()) {
        p += "<p class=\"note\">Views not redrawn: " + HtmlEscape(scene.error) + "</p>";
      }
      std::vector<Vec3> dense = {path.front()};
      for (size_t k = 0; k < steps.size(); ++k) {
        const store::StepRecord& s = steps[k];
        p += "<details" + std::string(k == 0 ? " open" : "") + "><summary>Decision step " +
             std::to_string(s.step) + "</summary>";
        if (renderer) {
          Pose pose{Position(s.pose_before), s.pose_before.value("yaw", 0.0)};
          render::Observation obs = renderer->Render(rig, pose);
          std::vector<std::vector<agent::Marker>> markers(obs.views.size());
          if (with_candidates) {
            agent::BodyPoints body;
            body.Build(obs, rig, tools);
            markers = agent::CandidateMarkers(
                agent::ProposeCandidates(obs, rig, body, tools, candidate_options),
                static_cast<int>(obs.views.size()));
          }
          for (size_t v = 0; v < obs.views.size(); ++v) {
            auto jpeg = agent::EncodeJpeg(obs.views[v], jpeg_quality, markers[v]);
            if (!jpeg.ok()) continue;
            const std::string name = "img/ep" + std::to_string(e.episode_id) + "_s" +
                                     std::to_string(s.step) + "_v" + std::to_string(v) + ".jpg";
            RETURN_IF_ERROR(out.Write(dir + "/" + name, *jpeg));
            ++images;
            p += "<img src=\"" + name + "\" width=\"192\" alt=\"view " + std::to_string(v) + "\">";
          }
          std::vector<Vec3> step_nodes(nodes.begin(), nodes.begin() + k + 1);
          agent::MapImageOptions mo;
          mo.size_px = map_px;
          auto map = agent::DrawMapImage({step_nodes, dense, pose}, mo);
          if (map.ok()) {
            const std::string name = "img/ep" + std::to_string(e.episode_id) + "_s" +
                                     std::to_string(s.step) + "_map.png";
            RETURN_IF_ERROR(out.Write(dir + "/" + name, *map));
            ++images;
            p += "<img src=\"" + name + "\" width=\"192\" alt=\"map image\">";
          }
        }
        for (const Json& q : s.path)
          dense.push_back({q[0].get<double>(), q[1].get<double>(), q[2].get<double>()});
        // The model's text per turn, from the cache when it has the answer.
        for (const Json& v : s.vlm_calls) {
          const std::string key = v.value("cache_key", "");
          std::string text;
          if (cache && !key.empty()) {
            auto hit = cache->Get(key, /*peek=*/true);
            if (hit.ok() && *hit) {
              Json m = Json::parse((*hit)->response, nullptr, false);
              if (m.is_object() && m.contains("content") && m["content"].is_string()) {
                text = m["content"].get<std::string>();
              }
            }
          }
          if (!text.empty()) {
            p += "<p><b>Model, turn " + std::to_string(v.value("turn", 0)) + ":</b></p><pre>" +
                 HtmlEscape(text) + "</pre>";
          }
        }
        p += "<table><thead><tr><th>turn</th><th>tool</th><th>arguments</th><th>status</th>"
             "<th>result</th></tr></thead><tbody>";
        for (const Json& c : s.tool_calls) {
          p += "<tr><td>" + std::to_string(c.value("turn", 0)) + "</td><th>" +
               HtmlEscape(c.value("name", "")) + "</th><td><pre>" +
               HtmlEscape(c.value("arguments", Json()).dump()) + "</pre></td><td>" +
               HtmlEscape(c.value("status", "")) + "</td><td><pre>" +
               HtmlEscape(c.value("result", Json()).dump()) + "</pre></td></tr>";
        }
        p += "</tbody></table></details>";
      }
      RETURN_IF_ERROR(
          out.Write(dir + "/" + page, Page("Episode " + std::to_string(e.episode_id), p)));
      ++pages;
    }
    list += "</tbody></table>";
    RETURN_IF_ERROR(out.Write(dir + "/index.html", Page(label, list)));
    std::sort(costs.begin(), costs.end());
    for (size_t i = 0; i < costs.size(); ++i) s_cost.points.push_back({double(i + 1), costs[i]});
    cost.push_back(s_cost);
  }
  body += "</ul>\n";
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

}  // namespace agnav::jobs
