// The conversions every area of the binding uses: Status to exceptions, and
// points between Python sequences and Vec3 (binding.h).
#include "python/binding.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace agnav::python {

[[noreturn]] void Raise(const Status& s) {
  switch (s.code()) {
    case Status::Code::kNotFound:
      throw py::key_error(s.message());
    case Status::Code::kInvalidArgument:
      throw py::value_error(s.message());
    default:
      throw std::runtime_error(s.message());
  }
}

Vec3 ToVec3(const py::handle& h, const char* what) {
  std::vector<double> v;
  try {
    v = h.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
    throw py::type_error(std::string(what) + " must be 3 numbers [x, y, z] (metres)");
  }
  if (v.size() != 3) throw py::value_error(std::string(what) + " must be 3 numbers [x, y, z]");
  for (double x : v) {
    if (!std::isfinite(x)) throw py::value_error(std::string(what) + " must be finite");
  }
  return {v[0], v[1], v[2]};
}

Vec3 ToVec3(const PointArg& p, const char* what) { return ToVec3(p.obj, what); }

std::vector<Vec3> ToVec3s(const PointsArg& points, const char* what) {
  if (!py::isinstance<py::iterable>(points.obj) || py::isinstance<py::str>(points.obj)) {
    throw py::type_error(std::string(what) + "s must be a sequence of [x, y, z] points");
  }
  std::vector<Vec3> out;
  for (const py::handle& p : points.obj) out.push_back(ToVec3(p, what));
  return out;
}

py::list PointList(const std::vector<Vec3>& points) {
  py::list out;
  for (const Vec3& p : points) out.append(py::make_tuple(p[0], p[1], p[2]));
  return out;
}

}  // namespace agnav::python
