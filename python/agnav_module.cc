// `import agnav`: the extension module _agnav. The areas of its API are
// bound in python/bind_*.cc (python/binding.h says what the binding owns);
// here they are registered in an order where each class exists before a
// signature names it.
#include "python/binding.h"

PYBIND11_MODULE(_agnav, m) {
  using namespace agnav::python;
  m.doc() =
      "agnav: the VLN-CE simulator, pathfinder, AgenticNav tools and metrics on the CPU.\n"
      "Frames as habitat-sim: metres, +Y up, yaw in radians about +Y, positive to the left.";
  BindDataset(m);
  BindPathFinder(m);
  BindSimulator(m);
  BindTools(m);
  BindMetrics(m);
}
