#include "server/cli/truth_report.h"

#include <fmt/format.h>

#include <algorithm>

#include "core/geometry/rotation.h"
#include "core/kinematics/joint_axes.h"

namespace handkin::cli {

void PrintModelAgainstTruth(const Model& m, const PhantomTruth& truth) {
  fmt::print("{:<6} {:<5} {:<5} {:>10} {:>10}\n", "joint", "true", "model", "axis_deg", "axis_mm");
  int same = 0, fitted = 0;
  for (const ModelJoint& j : m.joints) {
    if (!j.fitted) continue;
    const Joint* joint = &j.joint;
    ++fitted;
    const JointTruth& t = truth.joints[Index(*joint)];
    const std::string_view type = NameOf(j.type());
    same += j.type() == t.axes.type;
    const Eigen::Vector3d at = 0.5 * (truth.centroids[Index(InfoOf(*joint).parent)] +
                                      truth.centroids[Index(InfoOf(*joint).child)]);
    double worst_deg = 0, worst_mm = 0;
    for (const JointAxis& fa : j.axes.axes) {
      double best_deg = 180, best_mm = 0;
      for (const JointAxis& ta : t.axes.axes) {
        const double deg = RadToDeg(AxisAngle(fa.direction, ta.direction));
        if (deg >= best_deg) continue;
        best_deg = deg;
        best_mm = AxisOffsetNear(fa, ta, at);
      }
      worst_deg = std::max(worst_deg, best_deg);
      worst_mm = std::max(worst_mm, best_mm);
    }
    fmt::print("{:<6} {:<5} {:<5} {:>10.2f} {:>10.2f}\n", NameOf(*joint), NameOf(t.axes.type), type,
               worst_deg, worst_mm);
  }
  fmt::print("{} of {} fitted joints have the true type; {} DoF\n", same, fitted, m.dof);
}

}  // namespace handkin::cli
