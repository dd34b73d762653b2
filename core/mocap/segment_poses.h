// Segment poses from marker triples (Section II-F): in the reference frame a coordinate system
// is attached to each segment's three markers; the segment's motion from the reference frame
// to each posture frame is Horn's least-squares fit of its markers (absolute_orientation.h),
// the same rigid motion, reference posture -> posture, that registration gives for MRI. The
// result is a PoseSet, so the MRI path's fitting runs on it unchanged.
//
// Segments are the bones, except that the palm is one segment: markers on the skin cannot
// tell MC3, MC4 and MC5 apart (the paper models the palm with one joint instead of IMC3-5),
// so those three take the palm's motion and HandFitOptions::Preset("mocap") fits only IMC4
// between MC2 and the palm.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/fitting/pose_set.h"
#include "core/hand/topology.h"
#include "core/mocap/marker_trajectories.h"
#include "core/util/status.h"

namespace handkin {

// Which markers sit on which segment.
struct MarkerSet {
  // Per bone, its segment's marker names (three or more); MC3-MC5 share the palm's. Empty: the
  // segment was not recorded ("one finger is recorded at a time").
  std::array<std::vector<std::string>, kBoneCount> markers;

  // "<BONE>_1", "<BONE>_2", "<BONE>_3" for each bone ("PP2_1"), "PALM_1..3" for MC3-MC5.
  static MarkerSet Default();
  // Overrides on top of `base`: "PP2=a,b,c;PALM=x,y,z" (a bone name or PALM, then three or
  // more marker names). kInvalidArgument "markers-invalid" for anything else.
  static StatusOr<MarkerSet> Parse(std::string_view text, MarkerSet base = Default());
};

// A frame of the recording, by its number or its time (seconds).
struct FrameChoice {
  std::optional<int64_t> frame;
  std::optional<double> time;
};

struct SegmentPoseOptions {
  MarkerSet markers = MarkerSet::Default();
  FrameChoice reference;              // unset: the first frame
  std::vector<FrameChoice> postures;  // empty: every frame but the reference
};

struct SegmentFrame {
  Bone bone;  // the segment's bone (MC4 for the palm)
  // The bone coordinate system in the reference frame: origin at the markers' centroid, x from
  // the first marker to the second, z normal to the first three, y = z cross x.
  RigidTransform frame;
};

struct SegmentPoses {
  PoseSet poses;                       // postures named "f<frame number>"
  std::vector<SegmentFrame> segments;  // the segments found in the file
  std::vector<std::string> skipped;    // poses left out, and why
  int postures = 0;
  int64_t reference_frame = 0;  // its number in the recording
};

// kInvalidArgument "mocap-frames-invalid" for frames not in the recording, "markers-missing"
// when no segment has its markers in the file (or in the reference frame).
StatusOr<SegmentPoses> ComputeSegmentPoses(const MarkerTrajectories& markers,
                                           const SegmentPoseOptions& options);

}  // namespace handkin
