#include "core/export/vtp_writer.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <iterator>
#include <vector>

namespace handkin {
namespace {

std::vector<Eigen::Vector3d> VertexNormals(const TriangleMesh& mesh) {
  std::vector<Eigen::Vector3d> n(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    // The cross product's length is twice the area: area weighting for free.
    const Eigen::Vector3d face = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
    for (int v : t) n[v] += face;
  }
  for (auto& v : n) {
    const double len = v.norm();
    v = len > 0 ? Eigen::Vector3d(v / len) : Eigen::Vector3d::UnitZ();
  }
  return n;
}

}  // namespace

std::string VtpPolyData(const TriangleMesh& mesh) {
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  fmt::format_to(it,
                 "<?xml version=\"1.0\"?>\n"
                 "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
                 "  <PolyData>\n"
                 "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" "
                 "NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n",
                 mesh.vertices.size(), mesh.triangles.size());
  fmt::format_to(it,
                 "      <PointData Normals=\"Normals\">\n"
                 "        <DataArray type=\"Float64\" Name=\"Normals\" NumberOfComponents=\"3\" "
                 "format=\"ascii\">\n");
  for (const Eigen::Vector3d& n : VertexNormals(mesh))
    fmt::format_to(it, "{:.6f} {:.6f} {:.6f}\n", n.x(), n.y(), n.z());
  fmt::format_to(
      it,
      "        </DataArray>\n      </PointData>\n      <Points>\n"
      "        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
  for (const Eigen::Vector3d& p : mesh.vertices)
    fmt::format_to(it, "{:.9g} {:.9g} {:.9g}\n", p.x(), p.y(), p.z());
  fmt::format_to(it,
                 "        </DataArray>\n      </Points>\n      <Polys>\n"
                 "        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n");
  for (const auto& t : mesh.triangles) fmt::format_to(it, "{} {} {}\n", t[0], t[1], t[2]);
  fmt::format_to(it,
                 "        </DataArray>\n"
                 "        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n");
  for (size_t k = 1; k <= mesh.triangles.size(); ++k) fmt::format_to(it, "{}\n", 3 * k);
  fmt::format_to(it,
                 "        </DataArray>\n      </Polys>\n    </Piece>\n  </PolyData>\n"
                 "</VTKFile>\n");
  return fmt::to_string(out);
}

}  // namespace handkin
