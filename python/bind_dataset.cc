// agnav.Dataset: an ingested dataset's scenes, splits and episodes, the
// episodes as R2R-CE's dicts.
#include "python/binding.h"

#include <string>
#include <vector>

#include "store/dataset.h"

namespace agnav::python {
namespace {

py::dict EpisodeDict(const store::Episode& e) {
  py::dict d;
  d["episode_id"] = e.episode_id;
  d["trajectory_id"] = e.trajectory_id;
  d["scene_id"] = e.scene_id;
  d["scene_path"] = e.scene_path;
  d["start_position"] = std::vector<double>(e.start_position.begin(), e.start_position.end());
  d["start_rotation"] = std::vector<double>(e.start_rotation.begin(), e.start_rotation.end());
  py::list goals;
  for (const auto& g : e.goals) {
    py::dict gd;
    gd["position"] = std::vector<double>(g.position.begin(), g.position.end());
    gd["radius"] = g.radius;
    goals.append(gd);
  }
  d["goals"] = goals;
  py::dict instruction;
  instruction["instruction_text"] = e.instruction_text;
  instruction["instruction_tokens"] = e.instruction_tokens;
  d["instruction"] = instruction;
  py::list reference;
  for (const auto& p : e.reference_path) reference.append(std::vector<double>(p.begin(), p.end()));
  d["reference_path"] = reference;
  py::dict info;
  info["geodesic_distance"] = e.geodesic_distance ? py::cast(*e.geodesic_distance) : py::none();
  d["info"] = info;
  if (e.has_gt) {
    py::list locations;
    for (const auto& p : e.gt_locations) locations.append(std::vector<double>(p.begin(), p.end()));
    py::dict gt;
    gt["locations"] = locations;
    gt["actions"] = e.gt_actions;
    d["gt"] = gt;
  }
  return d;
}

}  // namespace

Dataset::Dataset(const std::string& path)
    : dataset_(Take(store::Dataset::Open(path, /*create=*/false))) {}

std::vector<std::string> Dataset::Scenes() {
  std::vector<std::string> ids;
  for (const auto& s : Take(dataset_->ListScenes())) ids.push_back(s.scene_id);
  return ids;
}

std::vector<std::string> Dataset::Splits() { return Take(dataset_->ListSplits()); }

py::list Dataset::Episodes(const std::string& split) {
  py::list out;
  for (const auto& e : Take(dataset_->LoadEpisodes(split))) out.append(EpisodeDict(e));
  return out;
}

std::string Dataset::Path() const { return dataset_->dir(); }

void BindDataset(py::module_& m) {
  py::class_<Dataset>(m, "Dataset", "An ingested agnav dataset (dataset.sqlite + scenes/).")
      .def(py::init<const std::string&>(), py::arg("path"),
           "Opens the dataset that `agnav ingest` wrote at path (read only).")
      .def("scenes", &Dataset::Scenes, "The ids of the ingested scenes.")
      .def("splits", &Dataset::Splits, "The episode splits.")
      .def("episodes", &Dataset::Episodes, py::arg("split"),
           "The episodes of `split` as dicts in the R2R-CE layout (episode_id, scene_id, "
           "start_position, start_rotation [x, y, z, w], goals [{position, radius}], "
           "instruction {instruction_text, instruction_tokens}, reference_path, info), with "
           "`gt` {locations, actions} when ground truth was ingested. Positions in metres.")
      .def_property_readonly("path", &Dataset::Path, "The dataset's folder.");
}

}  // namespace agnav::python
