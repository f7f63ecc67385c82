#pragma once

// The annotation tool uses the project's one normal implementation
// (semmap/camera/normals.h), shared with the forest's geometric features.
#include "semmap/camera/normals.h"

namespace semmap::annotate {

using semmap::blockSmoothedNormals;
using semmap::NormalOptions;
using semmap::pointImage;

}  // namespace semmap::annotate
