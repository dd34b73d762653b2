// Marker files as labs and OpenSim write them, and the errors bad ones get.
#include "core/mocap/marker_trajectories.h"

#include <gtest/gtest.h>

#include <cmath>

namespace handkin {
namespace {

// OpenSim's own layout: tabs, two empty cells after each marker name, a blank line after the
// X1 Y1 Z1 row, a missing marker as empty fields.
constexpr const char* kOpenSimTrc =
    "PathFileType\t4\t(X/Y/Z)\thand.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
    "OrigNumFrames\n"
    "100.00\t100.00\t3\t2\tmm\t100.00\t1\t3\n"
    "Frame#\tTime\tPP2_1\t\t\tPP2_2\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n"
    "1\t0.00\t1.0\t2.0\t3.0\t4.0\t5.0\t6.0\n"
    "2\t0.01\t1.5\t2.5\t3.5\t\t\t\n"
    "3\t0.02\t2.0\t3.0\t4.0\t7.0\t8.0\t9.0\t\n";

TEST(Trc, ReadsOpenSimsLayout) {
  const MarkerTrajectories m = ParseTrc(kOpenSimTrc).value();
  EXPECT_EQ(m.rate_hz, 100);
  EXPECT_EQ(m.markers, (std::vector<std::string>{"PP2_1", "PP2_2"}));
  EXPECT_EQ(m.frames, (std::vector<int64_t>{1, 2, 3}));
  EXPECT_DOUBLE_EQ(m.times[2], 0.02);
  EXPECT_EQ(m.positions[0][1], Eigen::Vector3d(4, 5, 6));
  EXPECT_TRUE(std::isnan(m.positions[1][1].x()));  // missing in frame 2
  EXPECT_EQ(m.positions[2][1], Eigen::Vector3d(7, 8, 9));
  EXPECT_EQ(m.FrameIndex(3), 2u);
  EXPECT_FALSE(m.FrameIndex(4));
  EXPECT_EQ(m.FrameAtTime(0.0102), 1u);
  EXPECT_FALSE(m.FrameAtTime(0.5));
}

TEST(Trc, ReadsBlankSeparatedMetresCrlfAndNaN) {
  const std::string text =
      "PathFileType 4 (X/Y/Z) hand.trc\r\n"
      "DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame "
      "OrigNumFrames\r\n"
      "60 60 2 1 m 60 10 2\r\n"
      "Frame# Time M1\r\n"
      "X1 Y1 Z1\r\n"
      "10 0.000 0.001 0.002 0.003\r\n"
      "11 0.0167 NaN NaN NaN\r\n";
  const MarkerTrajectories m = ParseTrc(text).value();
  EXPECT_EQ(m.frames, (std::vector<int64_t>{10, 11}));
  EXPECT_NEAR(m.positions[0][0].z(), 3.0, 1e-12);  // metres to millimetres
  EXPECT_TRUE(std::isnan(m.positions[1][0].y()));
}

TEST(Trc, WhatItWritesItReads) {
  const MarkerTrajectories m = ParseTrc(kOpenSimTrc).value();
  const MarkerTrajectories back = ParseTrc(WriteTrc(m, "x.trc")).value();
  EXPECT_EQ(back.markers, m.markers);
  EXPECT_EQ(back.frames, m.frames);
  for (size_t f = 0; f < m.frames.size(); ++f)
    for (size_t k = 0; k < m.markers.size(); ++k)
      for (int c = 0; c < 3; ++c) {
        if (std::isnan(m.positions[f][k][c])) {
          EXPECT_TRUE(std::isnan(back.positions[f][k][c]));
        } else {
          EXPECT_NEAR(back.positions[f][k][c], m.positions[f][k][c], 1e-6);
        }
      }
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

TEST(Trc, BadFilesGetErrorsThatNameTheLine) {
  const std::string good = kOpenSimTrc;
  const auto error = [](const std::string& text) {
    const auto r = ParseMarkerFile(text);
    EXPECT_FALSE(r.ok());
    return r.ok() ? std::string() : r.status().reason() + ": " + r.status().message();
  };
  EXPECT_NE(error(Replace(good, "\t3\t2\tmm", "\t3\t3\tmm")).find("NumMarkers"), std::string::npos);
  EXPECT_NE(error(Replace(good, "\tmm\t", "\tinches\t")).find("units"), std::string::npos);
  EXPECT_NE(error(Replace(good, "1.5\t2.5", "1.5\tabc")).find("line 8"), std::string::npos);
  EXPECT_NE(error(Replace(good, "3\t0.02", "2\t0.02")).find("increase"), std::string::npos);
  EXPECT_NE(error(Replace(good, "PP2_2", "PP2_1")).find("twice"), std::string::npos);
  EXPECT_NE(error(good.substr(0, good.rfind("3\t0.02"))).find("truncated"), std::string::npos);
  EXPECT_NE(error(Replace(good, "\t6.0\n", "\t6.0\t99\n")).find("values"), std::string::npos);
  EXPECT_EQ(error("PathFileType\t4\n").rfind("mocap-invalid", 0), 0u);
}

TEST(MarkerCsv, ReadsTheCsvVariant) {
  const MarkerTrajectories m = ParseMarkerFile(
                                   "# units=cm\n"
                                   "Frame,Time,PP2_1_X,PP2_1_Y,PP2_1_Z\n"
                                   "1,0,1,2,3\n"
                                   "2,0.01,,,\n")
                                   .value();
  EXPECT_EQ(m.markers, std::vector<std::string>{"PP2_1"});
  EXPECT_EQ(m.positions[0][0], Eigen::Vector3d(10, 20, 30));
  EXPECT_TRUE(std::isnan(m.positions[1][0].x()));
  EXPECT_FALSE(ParseMarkerFile("Frame,Time,A_X,B_Y,A_Z\n1,0,1,2,3\n").ok());
  EXPECT_FALSE(ParseMarkerFile("Frame,Time,A_X,A_Y,A_Z\n").ok());  // no frames
  EXPECT_FALSE(ParseMarkerFile("").ok());
}

}  // namespace
}  // namespace handkin
