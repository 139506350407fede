// Structural checks run before a file reaches Assimp.
//
// Assimp 5.2.5 loops forever on some truncated PLY files (measured: a binary
// PLY whose header is cut off spins in its reader), and accepts glb files
// whose declared length disagrees with the file. These checks refuse such
// files with a message naming the file, so ingest fails fast instead of
// hanging a batch job.
#pragma once

#include <string>

#include "base/status.h"

namespace agnav::ingest {

// OK for formats it does not know (they go to Assimp unchecked).
Status PrecheckMeshFile(const std::string& path);

}  // namespace agnav::ingest
