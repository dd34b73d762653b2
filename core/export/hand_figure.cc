#include "core/export/hand_figure.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <boost/geometry/algorithms/convex_hull.hpp>
#include <boost/geometry/algorithms/simplify.hpp>
#include <boost/geometry/geometries/linestring.hpp>
#include <boost/geometry/geometries/multi_point.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/polygon.hpp>
#include <boost/geometry/strategies/strategies.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "core/geometry/rotation.h"

namespace handkin {
namespace {

namespace bg = boost::geometry;
using Point2 = bg::model::d2::point_xy<double>;
using Line2 = bg::model::linestring<Point2>;

constexpr double kMaxRasterSide = 2000;  // pixels
constexpr size_t kMaxRings = 24;         // per bone and view
constexpr const char* kTypeColours[kJointTypeCount] = {"#1b9e77", "#d95f02", "#7570b3", "#e7298a",
                                                       "#66a61e", "#e6ab02", "#a6761d", "#666666"};

// A view: screen right, screen up, and toward the viewer, orthonormal, scanner frame.
struct View {
  const char* name;
  Eigen::Vector3d right, up, toward;
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const { return {right.dot(p), up.dot(p)}; }
};

std::array<View, 2> ViewsOf(const HandFrame& frame) {
  const Eigen::Vector3d up = frame.distal.normalized();
  auto view = [&up](const char* name, const Eigen::Vector3d& toward_guess) {
    const Eigen::Vector3d toward = (toward_guess - toward_guess.dot(up) * up).normalized();
    return View{name, up.cross(toward), up, toward};
  };
  // The back of the hand faces the viewer; then the thumb's side does.
  return {view("back of the hand", -frame.palmar), view("thumb side", frame.radial)};
}

// A bone's projected voxels on a raster of `pixel` mm over the box [lo, hi] (mm of the view),
// closed by one pixel, and its outline traced along the pixel edges (inside on the left) and
// simplified: closed rings in mm.
class Outline {
 public:
  Outline(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double pixel)
      : pixel_(pixel), origin_(lo - Eigen::Vector2d::Constant(3 * pixel)) {  // room to close
    w_ = static_cast<int>((hi.x() - origin_.x()) / pixel) + 4;
    h_ = static_cast<int>((hi.y() - origin_.y()) / pixel) + 4;
    inside_.assign(static_cast<size_t>(w_) * h_, 0);
  }

  void Mark(const Eigen::Vector2d& p) {
    const int x = static_cast<int>((p.x() - origin_.x()) / pixel_);
    const int y = static_cast<int>((p.y() - origin_.y()) / pixel_);
    if (x >= 0 && y >= 0 && x < w_ && y < h_) inside_[Index(x, y)] = 1;
  }

  // The projected centres of an oblique grid can miss single pixels inside the bone: a 3 x 3
  // dilation then erosion closes them without growing the outline.
  void Close() { inside_ = Morph(Morph(inside_, true), false); }

  std::vector<std::vector<Eigen::Vector2d>> Rings() const {
    // Directed edges between lattice vertices (x, y), inside on the left; at most two leave
    // a vertex (where two pixels touch at a corner).
    const int vw = w_ + 1;
    std::vector<std::array<int, 2>> out(static_cast<size_t>(vw) * (h_ + 1), {-1, -1});
    auto add = [&](int x0, int y0, int x1, int y1) {
      auto& slots = out[static_cast<size_t>(y0) * vw + x0];
      (slots[0] < 0 ? slots[0] : slots[1]) = y1 * vw + x1;
    };
    for (int y = 0; y < h_; ++y) {
      for (int x = 0; x < w_; ++x) {
        if (!In(x, y)) continue;
        if (!In(x, y - 1)) add(x, y, x + 1, y);
        if (!In(x + 1, y)) add(x + 1, y, x + 1, y + 1);
        if (!In(x, y + 1)) add(x + 1, y + 1, x, y + 1);
        if (!In(x - 1, y)) add(x, y + 1, x, y);
      }
    }
    std::vector<std::pair<double, std::vector<Eigen::Vector2d>>> rings;  // with their areas
    for (size_t start = 0; start < out.size(); ++start) {
      while (out[start][0] >= 0) {
        Line2 line;
        int v = static_cast<int>(start);
        do {
          line.push_back(Point2(origin_.x() + (v % vw) * pixel_, origin_.y() + (v / vw) * pixel_));
          auto& slots = out[v];
          const int next = slots[1] >= 0 ? slots[1] : slots[0];
          (slots[1] >= 0 ? slots[1] : slots[0]) = -1;
          v = next;
        } while (v != static_cast<int>(start) && v >= 0);
        line.push_back(line.front());
        Line2 simple;
        bg::simplify(line, simple, pixel_);    // the staircase goes, the shape stays
        if (simple.size() < 4) simple = line;  // a ring a few pixels across stays as it is
        std::vector<Eigen::Vector2d> ring;
        for (const Point2& p : simple) ring.emplace_back(p.x(), p.y());
        rings.push_back({std::abs(Area(simple)), std::move(ring)});
      }
    }
    // The largest rings first; specks (a few pixels, or a hundredth of the bone) go, and so do
    // rings beyond kMaxRings (a segmentation of scattered islands draws its largest parts,
    // not an SVG without bound); a bone that is only a speck keeps it.
    std::sort(rings.begin(), rings.end(),
              [](const auto& x, const auto& y) { return x.first > y.first; });
    const double least = rings.empty() ? 0 : std::max(4 * pixel_ * pixel_, 0.01 * rings[0].first);
    std::vector<std::vector<Eigen::Vector2d>> kept;
    for (auto& [area, ring] : rings)
      if (kept.empty() || (area >= least && kept.size() < kMaxRings))
        kept.push_back(std::move(ring));
    return kept;
  }

 private:
  size_t Index(int x, int y) const { return static_cast<size_t>(y) * w_ + x; }
  bool In(int x, int y) const {
    return x >= 0 && y >= 0 && x < w_ && y < h_ && inside_[Index(x, y)] != 0;
  }
  std::vector<uint8_t> Morph(const std::vector<uint8_t>& in, bool dilate) const {
    std::vector<uint8_t> out(in.size(), 0);
    for (int y = 1; y + 1 < h_; ++y) {
      for (int x = 1; x + 1 < w_; ++x) {
        bool any = false, all = true;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const bool v = in[Index(x + dx, y + dy)] != 0;
            any = any || v;
            all = all && v;
          }
        out[Index(x, y)] = dilate ? any : all;
      }
    }
    return out;
  }
  static double Area(const Line2& ring) {
    double a = 0;
    for (size_t i = 0; i + 1 < ring.size(); ++i)
      a += ring[i].x() * ring[i + 1].y() - ring[i + 1].x() * ring[i].y();
    return a / 2;
  }

  double pixel_;
  Eigen::Vector2d origin_;
  int w_ = 0, h_ = 0;
  std::vector<uint8_t> inside_;
};

// The projection of an index box: the box of its eight corners in the view (mm).
std::pair<Eigen::Vector2d, Eigen::Vector2d> Projected(const VoxelBox& box, const Grid& g,
                                                      const View& view) {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (int c = 0; c < 8; ++c) {
    Eigen::Vector3d ijk;
    for (int a = 0; a < 3; ++a) ijk[a] = static_cast<double>((c >> a) & 1 ? box.hi[a] : box.lo[a]);
    const Eigen::Vector2d p = view.Project(g.IndexToScanner(ijk));
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return {lo, hi};
}

// One view's drawing, in mm of the view (x right, y up); the caller maps it to pixels.
struct Drawing {
  struct Bone2 {
    Bone bone;
    std::vector<std::vector<Eigen::Vector2d>> rings;
  };
  struct Axis2 {
    Joint joint;
    JointType type;
    int index;
    Eigen::Vector2d a, b, centre;
    // The 95 % cone's two halves, each the projection of a cone with its apex on the axis
    // point: a wedge for an axis across the view, a disc for one pointing at the viewer.
    std::vector<std::vector<Eigen::Vector2d>> cones;
    double radius_mm = 0;
    std::string note;
  };
  std::vector<Bone2> bones;
  std::vector<Axis2> axes;
  Eigen::Vector2d lo{std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity()},
      hi = -lo;
  void Grow(const Eigen::Vector2d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
};

// The outline of the cone with its apex at p, axis `dir` (unit), half-angle theta and the
// given length, projected onto the view: the convex hull of the apex and its rim.
std::vector<Eigen::Vector2d> ProjectedCone(const View& view, const Eigen::Vector3d& p,
                                           const Eigen::Vector3d& dir, double theta,
                                           double length) {
  const Eigen::Vector3d u = dir.unitOrthogonal(), w = dir.cross(u);
  bg::model::multi_point<Point2> points;
  const Eigen::Vector2d apex = view.Project(p);
  points.push_back(Point2(apex.x(), apex.y()));
  constexpr int kRim = 24;
  for (int i = 0; i < kRim; ++i) {
    const double phi = DegToRad(360.0 * i / kRim);
    const Eigen::Vector3d b =
        std::cos(theta) * dir + std::sin(theta) * (std::cos(phi) * u + std::sin(phi) * w);
    const Eigen::Vector2d q = view.Project(p + length * b);
    points.push_back(Point2(q.x(), q.y()));
  }
  bg::model::polygon<Point2> hull;
  bg::convex_hull(points, hull);
  std::vector<Eigen::Vector2d> out;
  for (const Point2& q : hull.outer()) out.emplace_back(q.x(), q.y());
  return out;
}

void DrawAxes(const ModelKinematics& m, const View& view, double half, Drawing* d) {
  for (const JointInfo& info : AllJoints()) {
    const int j = Index(info.joint);
    if (!m.fitted[j] || !m.has_centroid[Index(info.parent)] || !m.has_centroid[Index(info.child)])
      continue;
    const Eigen::Vector3d mid =
        0.5 * (m.centroids[Index(info.parent)] + m.centroids[Index(info.child)]);
    const JointAxes& axes = m.axes[j];
    for (size_t k = 0; k < axes.axes.size(); ++k) {
      const Eigen::Vector3d dir = axes.axes[k].direction.normalized();
      const Eigen::Vector3d p = axes.axes[k].point + dir * dir.dot(mid - axes.axes[k].point);
      Drawing::Axis2 a{info.joint, axes.type, static_cast<int>(k)};
      a.centre = view.Project(p);
      a.a = view.Project(p - half * dir);
      a.b = view.Project(p + half * dir);
      a.note = fmt::format("{} {} axis {}", info.name, NameOf(axes.type), k + 1);
      if (k < m.uncertainty[j].size()) {
        const AxisUncertainty& u = m.uncertainty[j][k];
        // A cone wider than 85 deg says "direction unknown": drawn at 85 deg.
        const double theta = DegToRad(std::min(u.direction_deg_95, 85.0));
        if (std::isfinite(theta) && theta > 0) {
          for (const double sign : {1.0, -1.0}) {
            a.cones.push_back(ProjectedCone(view, p, sign * dir, theta, half));
            for (const Eigen::Vector2d& q : a.cones.back()) d->Grow(q);
          }
        }
        a.radius_mm = std::isfinite(u.position_mm_95) ? u.position_mm_95 : 0;
        a.note += fmt::format(": 95 % within {:.1f} deg, {:.1f} mm", u.direction_deg_95,
                              u.position_mm_95);
      }
      d->Grow(a.a);
      d->Grow(a.b);
      d->axes.push_back(std::move(a));
    }
  }
}

std::string Svg(const std::array<Drawing, 2>& drawings, const std::array<View, 2>& views,
                const HandFigureOptions& o) {
  const double gap = 20, margin = 10, title = 18, legend = 22;
  double widest = 0, tallest = 0;
  for (const Drawing& d : drawings) {
    widest = std::max(widest, d.hi.x() - d.lo.x());
    tallest = std::max(tallest, d.hi.y() - d.lo.y());
  }
  const double scale = o.view_width_px / std::max(widest, 1.0);  // px per mm
  const double view_h = tallest * scale;
  double x0 = margin;
  std::string body;
  for (size_t v = 0; v < drawings.size(); ++v) {
    const Drawing& d = drawings[v];
    const double w = (d.hi.x() - d.lo.x()) * scale;
    auto px = [&](const Eigen::Vector2d& p) {
      return Eigen::Vector2d(x0 + (p.x() - d.lo.x()) * scale,
                             margin + title + (d.hi.y() - p.y()) * scale);
    };
    body += fmt::format("<text x='{:.1f}' y='{:.1f}' font-size='12'>{}</text>", x0, margin + 12,
                        views[v].name);
    for (const Drawing::Bone2& b : d.bones) {
      std::string path;
      for (const auto& ring : b.rings) {
        for (size_t i = 0; i < ring.size(); ++i) {
          const Eigen::Vector2d q = px(ring[i]);
          path += fmt::format("{}{:.1f} {:.1f}", i == 0 ? "M" : "L", q.x(), q.y());
        }
        path += "Z";
      }
      body += fmt::format(
          "<path d='{}' fill='#e8dcc8' fill-opacity='0.75' stroke='#8a7a60' stroke-width='0.8' "
          "fill-rule='evenodd'><title>{}</title></path>",
          path, NameOf(b.bone));
    }
    for (const Drawing::Axis2& a : d.axes) {
      const char* colour = JointTypeColour(a.type);
      if (!a.cones.empty()) {
        std::string cone;
        for (const auto& half : a.cones)
          for (size_t i = 0; i < half.size(); ++i) {
            const Eigen::Vector2d q = px(half[i]);
            cone += fmt::format("{}{:.1f} {:.1f}{}", i == 0 ? "M" : "L", q.x(), q.y(),
                                i + 1 == half.size() ? "Z" : "");
          }
        body +=
            fmt::format("<path d='{}' fill='{}' fill-opacity='0.18' stroke='none'/>", cone, colour);
      }
      const Eigen::Vector2d p = px(a.a), q = px(a.b), c = px(a.centre);
      body += fmt::format(
          "<line x1='{:.1f}' y1='{:.1f}' x2='{:.1f}' y2='{:.1f}' stroke='{}' stroke-width='1.6'>"
          "<title>{}</title></line>",
          p.x(), p.y(), q.x(), q.y(), colour, a.note);
      if (a.radius_mm > 0) {
        body += fmt::format(
            "<circle cx='{:.1f}' cy='{:.1f}' r='{:.1f}' fill='none' stroke='{}' "
            "stroke-width='0.8'/>",
            c.x(), c.y(), std::max(1.0, a.radius_mm * scale), colour);
      }
      if (v == 0 && a.index == 0) {
        body += fmt::format("<text x='{:.1f}' y='{:.1f}' font-size='8' fill='#333'>{}</text>",
                            q.x() + 2, q.y(), NameOf(a.joint));
      }
    }
    x0 += w + gap;
  }
  // Room for the last view's axis names, and for the legend's eight types.
  const double width = std::max(x0 - gap + margin + 30, 8 * 52.0 + 2 * margin);
  const double legend_y = margin + title + view_h + 16;
  std::string legend_text;
  double lx = margin;
  for (const JointTypeInfo* t : AllJointTypes()) {
    legend_text += fmt::format(
        "<line x1='{:.1f}' y1='{:.1f}' x2='{:.1f}' y2='{:.1f}' stroke='{}' stroke-width='2'/>"
        "<text x='{:.1f}' y='{:.1f}' font-size='10'>{}</text>",
        lx, legend_y - 3, lx + 14, legend_y - 3, JointTypeColour(t->type), lx + 17, legend_y,
        t->name);
    lx += 52;
  }
  return fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{:.0f}' height='{:.0f}' "
      "viewBox='0 0 {:.0f} {:.0f}' role='img' aria-label='the hand and its joint axes'>"
      "<rect width='100%' height='100%' fill='#fff'/>{}{}</svg>",
      width, legend_y + legend - 10, width, legend_y + legend - 10, body, legend_text);
}

}  // namespace

bool HandFigureOptions::IsValid(std::string* why) const {
  auto fail = [why](std::string what) {
    if (why) *why = std::move(what);
    return false;
  };
  if (!(pixel_mm >= 0.05 && pixel_mm <= 10))
    return fail(fmt::format("pixel_mm {} is not in [0.05, 10]", pixel_mm));
  if (!(axis_half_length_mm > 0 && axis_half_length_mm <= 200))
    return fail(fmt::format("axis_half_length_mm {} is not in (0, 200]", axis_half_length_mm));
  if (view_width_px < 50 || view_width_px > 4000)
    return fail(fmt::format("view_width_px {} is not in [50, 4000]", view_width_px));
  return true;
}

const char* JointTypeColour(JointType type) {
  return kTypeColours[static_cast<int>(type) % kJointTypeCount];
}

StatusOr<std::string> HandFigureSvg(const LabelVolume& labels, const ModelKinematics& model,
                                    const HandFigureOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("figure-options-invalid", why);
  if (labels.bone_codes.size() != static_cast<size_t>(labels.grid.VoxelCount()))
    return InvalidArgumentError("figure-labels-invalid", "the label map's data and grid differ");
  const std::array<View, 2> views = ViewsOf(model.frame);
  const Grid& g = labels.grid;
  const std::array<VoxelBox, kBoneCount> boxes = labels.BoneBoxes();
  // Each view's raster: as asked, never finer than the grid's longest step as the view sees
  // it (so that the projected voxel centres leave no gaps; the closing mends an oblique
  // grid's), and at most kMaxRasterSide pixels across the largest bone, so that a label map of
  // any size gets rasters of bounded memory.
  std::array<double, 2> pixel{};
  for (size_t v = 0; v < views.size(); ++v) {
    const Eigen::Matrix3d d3 = g.Directions();
    pixel[v] = options.pixel_mm;
    for (int k = 0; k < 3; ++k)
      pixel[v] = std::max(pixel[v], views[v].Project(d3.col(k)).cwiseAbs().maxCoeff());
    for (const VoxelBox& box : boxes) {
      if (box.empty()) continue;
      const auto [lo, hi] = Projected(box, g, views[v]);
      pixel[v] = std::max(pixel[v], (hi - lo).maxCoeff() / kMaxRasterSide);
    }
  }
  std::array<std::vector<std::pair<Bone, Outline>>, 2> outlines;
  std::array<int, kBoneCount + 1> slot{};  // a bone code's outline, -1 for none
  slot.fill(-1);
  for (const BoneInfo& info : AllBones()) {
    const VoxelBox& box = boxes[Index(info.bone)];
    if (box.empty()) continue;
    slot[LabelVolume::CodeOf(info.bone)] = static_cast<int>(outlines[0].size());
    for (size_t v = 0; v < views.size(); ++v) {
      const auto [lo, hi] = Projected(box, g, views[v]);
      outlines[v].emplace_back(info.bone, Outline(lo, hi, pixel[v]));
    }
  }
  if (outlines[0].empty())
    return FailedPreconditionError("figure-no-bones", "the label map holds no bone");
  const Eigen::Matrix3d d = g.Directions();
  int64_t n = 0;
  for (int64_t k = 0; k < g.dims[2]; ++k)
    for (int64_t j = 0; j < g.dims[1]; ++j)
      for (int64_t i = 0; i < g.dims[0]; ++i, ++n) {
        const uint8_t code = labels.bone_codes[n];
        if (code == 0 || code > kBoneCount || slot[code] < 0) continue;
        const Eigen::Vector3d x = d * Eigen::Vector3d(i, j, k) + g.Origin();
        for (size_t v = 0; v < views.size(); ++v)
          outlines[v][slot[code]].second.Mark(views[v].Project(x));
      }
  std::array<Drawing, 2> drawings;
  for (size_t v = 0; v < views.size(); ++v) {
    for (auto& [bone, outline] : outlines[v]) {
      outline.Close();
      Drawing::Bone2 drawn{bone, outline.Rings()};
      for (const auto& ring : drawn.rings)
        for (const Eigen::Vector2d& p : ring) drawings[v].Grow(p);
      drawings[v].bones.push_back(std::move(drawn));
    }
    DrawAxes(model, views[v], options.axis_half_length_mm, &drawings[v]);
    // Bones too small to outline and no axis: an empty view, not an infinite one.
    if (!std::isfinite(drawings[v].lo.x())) drawings[v].Grow(Eigen::Vector2d::Zero());
  }
  return Svg(drawings, views, options);
}

}  // namespace handkin
