// The hand and its joint axes as a picture (issue 17; like the paper's Fig. 9), for the top of
// the report page and the .osim bundle's preview.svg: one self-contained SVG, no scripts.
//
// Two views of the reference posture, drawn to one scale: onto the back of the hand (distal
// up) and from the thumb's side (distal up). In each, every bone's outline - its segmented
// voxels projected onto the view, closed over the gaps a coarse grid leaves, traced along the
// pixel edges and simplified to the raster's size - and every fitted joint's axes as lines
// through the axis point nearest the joint (midway between the two bones' centroids, as the
// fit and its uncertainty use), coloured by joint type. Where the model has an uncertainty,
// the axis carries its 95 % direction cone (a wedge) and position radius (a circle): the
// error bars of the axes. Each axis's line has a tooltip with its joint, type and figures.
//
// The views come from the model's hand frame, so a left hand comes out as the mirror image
// of a right one: the thumb on the left in the back view of a right hand, on the right in a
// left hand's.
#pragma once

#include <string>

#include "core/fitting/model.h"
#include "core/kinematics/joint_type.h"
#include "core/util/status.h"
#include "core/volume/volume.h"

namespace handkin {

struct HandFigureOptions {
  double pixel_mm = 0.5;  // the outlines' raster; never finer than the grid's coarsest step
  double axis_half_length_mm = 12;
  int view_width_px = 420;  // the wider view's width; the other is drawn to the same scale

  bool IsValid(std::string* why) const;
};

// kInvalidArgument "figure-options-invalid" for bad options, "figure-labels-invalid" for a
// label map whose data do not fill its grid; kFailedPrecondition "figure-no-bones" when it
// holds no bone.
StatusOr<std::string> HandFigureSvg(const LabelVolume& reference_labels,
                                    const ModelKinematics& model,
                                    const HandFigureOptions& options = {});

// The colour of a joint type in every figure of the report ("#1b9e77").
const char* JointTypeColour(JointType type);

}  // namespace handkin
