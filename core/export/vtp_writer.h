// VTK XML PolyData (.vtp): the mesh format OpenSim's own models ship their bones in.
//
// ASCII, little-endian header, one Piece: Points (Float64), point Normals (area-weighted, for
// smooth shading in OpenSim's viewer), and Polys (connectivity and offsets, Int32). The .vtp
// schema is VTK's "VTKFile type=PolyData version=0.1".
#pragma once

#include <string>

#include "core/geometry/triangle_mesh.h"

namespace handkin {

std::string VtpPolyData(const TriangleMesh& mesh);

}  // namespace handkin
