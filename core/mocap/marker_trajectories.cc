#include "core/mocap/marker_trajectories.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <iterator>

namespace handkin {
namespace {

Status Invalid(size_t line, std::string_view why) {
  return InvalidArgumentError("mocap-invalid", fmt::format("line {}: {}", line, why));
}

std::vector<std::string_view> Lines(std::string_view text) {
  std::vector<std::string_view> lines;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
  return lines;
}

// Tab-separated lines keep their empty fields (missing markers); others split on blanks.
std::vector<std::string_view> Fields(std::string_view line, char separator) {
  std::vector<std::string_view> out;
  if (separator == ' ') {
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      const size_t start = i;
      while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      if (i > start) out.push_back(line.substr(start, i - start));
    }
    return out;
  }
  size_t start = 0;
  while (true) {
    const size_t end = line.find(separator, start);
    std::string_view f = line.substr(start, end == std::string_view::npos ? end : end - start);
    while (!f.empty() && f.front() == ' ') f.remove_prefix(1);
    while (!f.empty() && f.back() == ' ') f.remove_suffix(1);
    out.push_back(f);
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return out;
}

// A number, or NaN for an empty field or "NaN"; nullopt for anything else.
std::optional<double> Number(std::string_view f) {
  if (f.empty()) return NAN;
  std::string s(f);
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (s == "nan" || s == "-nan") return NAN;
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<double> MillimetresPer(std::string_view units) {
  std::string u(units);
  for (char& c : u) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (u == "mm") return 1.0;
  if (u == "cm") return 10.0;
  if (u == "m") return 1000.0;
  return std::nullopt;
}

bool IsBlank(std::string_view line) {
  return std::all_of(line.begin(), line.end(),
                     [](char c) { return std::isspace(static_cast<unsigned char>(c)); });
}

// One data row: frame, time, then three numbers per marker (missing trailing fields: NaN).
Status AddRow(MarkerTrajectories& m, const std::vector<std::string_view>& f, size_t line,
              double scale) {
  const size_t want = 2 + 3 * m.markers.size();
  if (f.size() > want) {
    // Trailing empty fields are common (a tab after the last value).
    for (size_t i = want; i < f.size(); ++i)
      if (!f[i].empty()) return Invalid(line, fmt::format("{} values for {}", f.size(), want));
  }
  const auto frame = Number(f.empty() ? std::string_view() : f[0]);
  const auto time = Number(f.size() > 1 ? f[1] : std::string_view());
  if (!frame || std::isnan(*frame) || *frame != std::floor(*frame))
    return Invalid(line, "the frame number is not a whole number");
  // Bounded so that it converts to an integer (found by the fuzzer: 3e91).
  if (std::abs(*frame) > 1e15) return Invalid(line, "the frame number is beyond 1e15");
  if (!time || std::isnan(*time)) return Invalid(line, "the time is not a number");
  std::vector<Eigen::Vector3d> row(m.markers.size(), Eigen::Vector3d::Constant(NAN));
  for (size_t k = 0; k < m.markers.size(); ++k) {
    for (int c = 0; c < 3; ++c) {
      const size_t i = 2 + 3 * k + static_cast<size_t>(c);
      const std::string_view field = i < f.size() ? f[i] : std::string_view();
      const auto v = Number(field);
      if (!v) {
        return Invalid(line, fmt::format("marker {}: '{}' is not a number", m.markers[k],
                                         field.substr(0, 64)));
      }
      row[k][c] = *v * scale;
    }
  }
  if (!m.frames.empty() && *frame <= static_cast<double>(m.frames.back()))
    return Invalid(line, "frame numbers must increase");
  m.frames.push_back(static_cast<int64_t>(*frame));
  m.times.push_back(*time);
  m.positions.push_back(std::move(row));
  return Status::Ok();
}

Status CheckNames(const MarkerTrajectories& m, size_t line) {
  if (m.markers.empty()) return Invalid(line, "no marker names");
  std::vector<std::string> sorted(m.markers);
  std::sort(sorted.begin(), sorted.end());
  const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
  if (dup != sorted.end()) return Invalid(line, fmt::format("marker {} named twice", *dup));
  return Status::Ok();
}

}  // namespace

std::optional<size_t> MarkerTrajectories::MarkerIndex(std::string_view name) const {
  const auto it = std::find(markers.begin(), markers.end(), name);
  if (it == markers.end()) return std::nullopt;
  return static_cast<size_t>(it - markers.begin());
}

std::optional<size_t> MarkerTrajectories::FrameIndex(int64_t frame_number) const {
  const auto it = std::lower_bound(frames.begin(), frames.end(), frame_number);
  if (it == frames.end() || *it != frame_number) return std::nullopt;
  return static_cast<size_t>(it - frames.begin());
}

std::optional<size_t> MarkerTrajectories::FrameAtTime(double seconds) const {
  if (times.empty()) return std::nullopt;
  size_t best = 0;
  for (size_t i = 1; i < times.size(); ++i)
    if (std::abs(times[i] - seconds) < std::abs(times[best] - seconds)) best = i;
  const double tolerance = rate_hz > 0 ? 0.5 / rate_hz : 1e-3;
  if (std::abs(times[best] - seconds) > tolerance) return std::nullopt;
  return best;
}

StatusOr<MarkerTrajectories> ParseTrc(std::string_view text) {
  const std::vector<std::string_view> lines = Lines(text);
  if (lines.size() < 5 || lines[0].rfind("PathFileType", 0) != 0)
    return Invalid(1, "not a TRC file (it starts with PathFileType)");
  const char sep = lines[1].find('\t') != std::string_view::npos ? '\t' : ' ';
  const auto keys = Fields(lines[1], sep), values = Fields(lines[2], sep);
  MarkerTrajectories m;
  double scale = 1.0;
  int64_t frames_said = -1, markers_said = -1;
  for (size_t i = 0; i < keys.size() && i < values.size(); ++i) {
    if (keys[i] == "Units") {
      const auto s = MillimetresPer(values[i]);
      if (!s) return Invalid(3, fmt::format("units '{}': mm, cm or m", values[i].substr(0, 64)));
      scale = *s;
    } else if (keys[i] == "DataRate" || keys[i] == "NumFrames" || keys[i] == "NumMarkers") {
      const auto v = Number(values[i]);
      // Bounded so that the counts convert to integers (found by the fuzzer: 5e110).
      if (!v || std::isnan(*v) || *v < 0 || *v > 1e15)
        return Invalid(3, fmt::format("{} is not a number from 0 to 1e15", keys[i]));
      if (keys[i] == "DataRate") m.rate_hz = *v;
      if (keys[i] == "NumFrames") frames_said = static_cast<int64_t>(*v);
      if (keys[i] == "NumMarkers") markers_said = static_cast<int64_t>(*v);
    }
  }
  if (markers_said < 0) return Invalid(2, "no NumMarkers");
  const char name_sep = lines[3].find('\t') != std::string_view::npos ? '\t' : ' ';
  const auto names = Fields(lines[3], name_sep);
  if (names.size() < 2 || names[0] != "Frame#") return Invalid(4, "expected 'Frame# Time ...'");
  for (size_t i = 2; i < names.size(); ++i)
    if (!names[i].empty()) m.markers.emplace_back(names[i]);
  HANDKIN_RETURN_IF_ERROR(CheckNames(m, 4));
  if (static_cast<int64_t>(m.markers.size()) != markers_said) {
    return Invalid(
        4, fmt::format("{} marker names, NumMarkers says {}", m.markers.size(), markers_said));
  }
  for (size_t i = 5; i < lines.size(); ++i) {
    if (IsBlank(lines[i])) continue;  // the blank line after the header, a trailing newline
    const char row_sep = lines[i].find('\t') != std::string_view::npos ? '\t' : ' ';
    HANDKIN_RETURN_IF_ERROR(AddRow(m, Fields(lines[i], row_sep), i + 1, scale));
  }
  if (m.frames.empty()) return Invalid(lines.size(), "no frames");
  if (frames_said >= 0 && static_cast<int64_t>(m.frames.size()) < frames_said) {
    return Invalid(lines.size(), fmt::format("{} frames, NumFrames says {} (truncated?)",
                                             m.frames.size(), frames_said));
  }
  return m;
}

StatusOr<MarkerTrajectories> ParseMarkerCsv(std::string_view text) {
  std::vector<std::string_view> lines = Lines(text);
  size_t first = 0;
  double scale = 1.0;
  if (!lines.empty() && lines[0].rfind("#", 0) == 0) {
    const size_t eq = lines[0].find("units=");
    if (eq == std::string_view::npos) return Invalid(1, "expected '# units=mm|cm|m'");
    const auto s = MillimetresPer(lines[0].substr(eq + 6));
    if (!s) return Invalid(1, "units: mm, cm or m");
    scale = *s;
    first = 1;
  }
  if (lines.size() <= first) return Invalid(1, "no header");
  const auto header = Fields(lines[first], ',');
  if (header.size() < 5 || (header.size() - 2) % 3 != 0)
    return Invalid(first + 1, "expected Frame,Time,<marker>_X,<marker>_Y,<marker>_Z,...");
  MarkerTrajectories m;
  for (size_t i = 2; i < header.size(); i += 3) {
    const std::string_view x = header[i];
    if (x.size() < 3 || (x.substr(x.size() - 2) != "_X" && x.substr(x.size() - 2) != "_x"))
      return Invalid(first + 1, fmt::format("column '{}' should be <marker>_X", x));
    const std::string_view name = x.substr(0, x.size() - 2);
    for (int c = 1; c < 3; ++c) {
      const std::string_view col = header[i + static_cast<size_t>(c)];
      const char axis = "XYZ"[c];
      if (col.size() != name.size() + 2 || col.substr(0, name.size()) != name ||
          std::toupper(static_cast<unsigned char>(col.back())) != axis)
        return Invalid(first + 1, fmt::format("column '{}' should be {}_{}", col, name, axis));
    }
    m.markers.emplace_back(name);
  }
  HANDKIN_RETURN_IF_ERROR(CheckNames(m, first + 1));
  for (size_t i = first + 1; i < lines.size(); ++i) {
    if (IsBlank(lines[i])) continue;
    HANDKIN_RETURN_IF_ERROR(AddRow(m, Fields(lines[i], ','), i + 1, scale));
  }
  if (m.frames.empty()) return Invalid(lines.size(), "no frames");
  return m;
}

std::string_view MarkerFileFormat(std::string_view text) {
  return text.rfind("PathFileType", 0) == 0 ? "trc" : "csv";
}

StatusOr<MarkerTrajectories> ParseMarkerFile(std::string_view text) {
  return MarkerFileFormat(text) == "trc" ? ParseTrc(text) : ParseMarkerCsv(text);
}

std::string WriteTrc(const MarkerTrajectories& m, std::string_view file_name) {
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  fmt::format_to(it, "PathFileType\t4\t(X/Y/Z)\t{}\n", file_name);
  fmt::format_to(it,
                 "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
                 "OrigDataStartFrame\tOrigNumFrames\n");
  fmt::format_to(it, "{:.2f}\t{:.2f}\t{}\t{}\tmm\t{:.2f}\t{}\t{}\n", m.rate_hz, m.rate_hz,
                 m.frames.size(), m.markers.size(), m.rate_hz, m.frames.empty() ? 1 : m.frames[0],
                 m.frames.size());
  fmt::format_to(it, "Frame#\tTime");
  for (const std::string& name : m.markers) fmt::format_to(it, "\t{}\t\t", name);
  fmt::format_to(it, "\n\t");
  for (size_t k = 1; k <= m.markers.size(); ++k) fmt::format_to(it, "\tX{0}\tY{0}\tZ{0}", k);
  fmt::format_to(it, "\n\n");
  for (size_t f = 0; f < m.frames.size(); ++f) {
    fmt::format_to(it, "{}\t{:.5f}", m.frames[f], m.times[f]);
    for (const Eigen::Vector3d& p : m.positions[f]) {
      for (int c = 0; c < 3; ++c) {
        if (std::isnan(p[c])) {
          fmt::format_to(it, "\t");
        } else {
          fmt::format_to(it, "\t{:.6f}", p[c]);
        }
      }
    }
    fmt::format_to(it, "\n");
  }
  return fmt::to_string(out);
}

}  // namespace handkin
