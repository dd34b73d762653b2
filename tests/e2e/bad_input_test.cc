// Hostile input through the real service (issue 12): `handkin serve` on loopback, a real data
// directory, every request over HTTP. One test walks a table of bad requests over every
// endpoint; each must be answered with problem+json of a stable type, the server must stay up,
// and nothing the service had accepted may change (files, database rows, what the API shows),
// nor may a temporary file be left behind. The other tests are the integrity findings of the
// issue: a labels/image pair stored concurrently, a second registration, a deleted hand's files.
//
// The expected answers are the service's contract after issue 12: the table is a
// specification, not a record of what some build answered. Reasons not spelled out in the issue
// are taken from the code that raises them today (`// reason from <file>`).
#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sqlite3.h>
#include <sys/socket.h>
#include <unistd.h>
#include <zlib.h>

#include <array>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <latch>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "tests/support/server_process.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using Headers = std::vector<std::pair<std::string, std::string>>;

// The public contract of every problem's `type` (api/problem.h, kProblemTypeBase).
constexpr std::string_view kProblemBase = "https://handkin.dev/problems/";

// ---- Text -------------------------------------------------------------------------------------

// Well-formed UTF-8 (RFC 3629): no overlong forms, no surrogates, nothing above U+10FFFF.
bool IsUtf8(std::string_view s) {
  size_t i = 0;
  while (i < s.size()) {
    const auto lead = static_cast<unsigned char>(s[i]);
    if (lead < 0x80) {
      ++i;
      continue;
    }
    size_t more = 0;
    uint32_t cp = 0;
    if (lead >= 0xC2 && lead <= 0xDF) {
      more = 1;
      cp = lead & 0x1Fu;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      more = 2;
      cp = lead & 0x0Fu;
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      more = 3;
      cp = lead & 0x07u;
    } else {
      return false;  // a continuation byte first, C0, C1 or F5..FF
    }
    if (i + more >= s.size()) return false;
    for (size_t k = 1; k <= more; ++k) {
      const auto b = static_cast<unsigned char>(s[i + k]);
      if ((b & 0xC0u) != 0x80u) return false;
      cp = (cp << 6) | (b & 0x3Fu);
    }
    if ((more == 2 && cp < 0x800) || (more == 3 && (cp < 0x10000 || cp > 0x10FFFF)) ||
        (cp >= 0xD800 && cp <= 0xDFFF)) {
      return false;
    }
    i += more + 1;
  }
  return true;
}

// For failure messages: at most `max` bytes, anything unprintable as \xNN.
std::string Printable(std::string_view s, size_t max = 240) {
  std::string out;
  for (size_t i = 0; i < s.size() && i < max; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
    } else {
      out += fmt::format("\\x{:02x}", c);
    }
  }
  if (s.size() > max) out += fmt::format("... ({} bytes)", s.size());
  return out;
}

// ---- HTTP, byte for byte ---------------------------------------------------------------------
// A client of its own rather than the support library's: the table needs requests no
// well-behaved library sends (a literal '+' or "/../" in a path, %FF, a lowercase scheme,
// broken chunked encoding, a request that is not HTTP), a deadline on every request (a server
// that hangs must fail the row, not the test run) and to hear a refusal that comes before the
// body has been sent.

struct Answer {
  int status = 0;                              // 0: no (complete) response
  std::map<std::string, std::string> headers;  // names in lower case
  std::string body;
  double seconds = 0;
  std::string failure;  // what went wrong on the wire, if anything

  std::string Header(const std::string& lower_case_name) const {
    const auto it = headers.find(lower_case_name);
    return it == headers.end() ? "" : it->second;
  }
  nlohmann::json Json() const { return nlohmann::json::parse(body, nullptr, false); }
};

// The `type` of a problem+json answer; empty when there is none.
std::string ProblemType(const Answer& a) {
  const nlohmann::json j = a.Json();
  return j.is_object() && j.contains("type") && j["type"].is_string() ? j["type"].get<std::string>()
                                                                      : "";
}

// Whether a JSON object has `key` with a value other than null.
bool Has(const nlohmann::json& j, const char* key) {
  return j.is_object() && j.contains(key) && !j[key].is_null();
}

// A posture's label map's content hash ({"labels": {"sha256": ...}}); empty when it has none.
std::string LabelsSha256(const nlohmann::json& posture) {
  if (!Has(posture, "labels") || !posture["labels"].is_object()) return "";
  const nlohmann::json& labels = posture["labels"];
  return labels.contains("sha256") && labels["sha256"].is_string()
             ? labels["sha256"].get<std::string>()
             : "";
}

// The status of the first response head in `in`, 0 while it is incomplete.
int HeadStatus(const std::string& in) {
  if (in.find("\r\n\r\n") == std::string::npos || in.rfind("HTTP/1.", 0) != 0 || in.size() < 12)
    return 0;
  return std::atoi(in.c_str() + 9);
}

std::string Dechunk(std::string_view body) {
  std::string out;
  while (!body.empty()) {
    const size_t eol = body.find("\r\n");
    if (eol == std::string_view::npos) break;
    const size_t n = std::strtoul(std::string(body.substr(0, eol)).c_str(), nullptr, 16);
    if (n == 0 || eol + 2 + n > body.size()) break;
    out.append(body.substr(eol + 2, n));
    body.remove_prefix(std::min(body.size(), eol + 2 + n + 2));
  }
  return out;
}

// The first final (non-1xx) response in `in`; false while more bytes are needed (before the
// connection closed, `eof`).
bool ParseResponse(std::string_view in, bool eof, Answer* out) {
  while (true) {
    const size_t end = in.find("\r\n\r\n");
    if (end == std::string_view::npos || in.rfind("HTTP/1.", 0) != 0) return false;
    const int status = std::atoi(std::string(in.substr(9, 3)).c_str());
    if (status >= 100 && status < 200) {  // 100 Continue and the like
      in.remove_prefix(end + 4);
      continue;
    }
    Answer a;
    a.status = status;
    std::string_view lines = in.substr(0, end);
    const size_t status_line_end = lines.find("\r\n");
    lines.remove_prefix(status_line_end == std::string_view::npos ? lines.size()
                                                                  : status_line_end + 2);
    while (!lines.empty()) {
      const size_t eol = std::min(lines.size(), lines.find("\r\n"));
      const std::string_view line = lines.substr(0, eol);
      const size_t colon = line.find(':');
      if (colon != std::string_view::npos) {
        std::string name(line.substr(0, colon));
        for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        std::string_view value = line.substr(colon + 1);
        while (!value.empty() && value.front() == ' ') value.remove_prefix(1);
        a.headers[name] = std::string(value);
      }
      lines.remove_prefix(std::min(lines.size(), eol + 2));
    }
    std::string_view body = in.substr(end + 4);
    if (a.headers.count("content-length")) {
      const size_t length = std::strtoull(a.headers["content-length"].c_str(), nullptr, 10);
      if (body.size() < length) {
        if (!eof) return false;
        a.failure = fmt::format("the body ended after {} of {} bytes", body.size(), length);
      }
      a.body = std::string(body.substr(0, length));
    } else if (status == 204 || status == 304) {
      a.body.clear();
    } else {
      if (!eof) return false;  // "Connection: close": the body ends with the connection
      a.body = a.Header("transfer-encoding").find("chunked") != std::string::npos
                   ? Dechunk(body)
                   : std::string(body);
    }
    *out = std::move(a);
    return true;
  }
}

class Socket {
 public:
  explicit Socket(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) return;
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<uint16_t>(port));
    ::inet_pton(AF_INET, "127.0.0.1", &address.sin_addr);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
      ::close(fd_);
      fd_ = -1;
      return;
    }
    ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
  }
  ~Socket() {
    if (fd_ >= 0) ::close(fd_);
  }
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;
  bool ok() const { return fd_ >= 0; }

  // Sends all of `bytes` unless the deadline passes, the peer goes away or (stop_if_answered)
  // the server has begun to answer; whether all was sent.
  bool Send(std::string_view bytes, Clock::time_point deadline, bool stop_if_answered) {
    while (!bytes.empty()) {
      const short events = static_cast<short>(POLLOUT | (stop_if_answered ? POLLIN : 0));
      const int ready = Poll(events, deadline);
      if (ready <= 0 || (ready & (POLLIN | POLLERR | POLLHUP)) != 0) return false;
      const ssize_t n = ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
        return false;  // EPIPE, ECONNRESET: the server closed; its answer may be waiting
      }
      bytes.remove_prefix(static_cast<size_t>(n));
    }
    return true;
  }

  // Appends what arrives to `in` until `enough(in)`, the connection ends, or the deadline.
  void Receive(std::string& in, Clock::time_point deadline,
               const std::function<bool(const std::string&)>& enough) {
    while (!eof_ && !enough(in)) {
      if (Poll(POLLIN, deadline) <= 0) return;
      char buffer[1 << 16];
      const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
      if (n <= 0) {
        eof_ = true;
        return;
      }
      in.append(buffer, static_cast<size_t>(n));
    }
  }
  bool eof() const { return eof_; }

 private:
  // revents, 0 when the deadline passed, -1 on error.
  int Poll(short events, Clock::time_point deadline) {
    while (true) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left <= 0) return 0;
      pollfd p{fd_, events, 0};
      const int r = ::poll(&p, 1, static_cast<int>(std::min<int64_t>(left, 1000)));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) return -1;
      if (r > 0) return p.revents;
    }
  }

  int fd_ = -1;
  bool eof_ = false;
};

// Bodies larger than this are announced with "Expect: 100-continue", as curl does: a server
// that refuses on the headers alone (401, 404, 413) is heard before the body is sent.
constexpr size_t kExpectContinueAbove = 64 * 1024;

// One request on its own connection: `head` as it is (request line, headers, blank line),
// then `body`.
Answer Exchange(int port, const std::string& head, std::string_view body, bool expect_continue,
                double timeout_seconds = 60) {
  Answer a;
  const auto start = Clock::now();
  const auto deadline = start + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(timeout_seconds));
  Socket conn(port);
  if (!conn.ok()) {
    a.failure = fmt::format("cannot connect to port {}: {}", port, std::strerror(errno));
    return a;
  }
  std::string in;
  // A server may answer (and close) before it has read everything: its answer still counts.
  bool send_body = conn.Send(head, deadline, false) && !body.empty();
  if (send_body && expect_continue) {
    // RFC 9110 10.1.1: wait a while for 100 Continue or a final answer, then send anyway.
    conn.Receive(in, std::min(deadline, Clock::now() + std::chrono::seconds(1)),
                 [](const std::string& got) { return HeadStatus(got) != 0; });
    const int first = HeadStatus(in);
    if (first == 100) {
      in.erase(0, in.find("\r\n\r\n") + 4);
    } else if (first != 0) {
      send_body = false;  // answered on the headers alone
    }
  }
  if (send_body) conn.Send(body, deadline, /*stop_if_answered=*/true);
  conn.Receive(in, deadline, [](const std::string& got) {
    Answer probe;
    return ParseResponse(got, false, &probe);
  });
  if (!ParseResponse(in, true, &a)) {
    a = Answer();
    a.failure = in.empty() ? (conn.eof() ? "the connection closed without an answer"
                                         : "no answer before the deadline")
                           : "an incomplete answer: " + Printable(in, 120);
  }
  a.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return a;
}

std::string RequestHead(const std::string& method, const std::string& target,
                        const Headers& headers, size_t body_size) {
  std::string head =
      method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  for (const auto& [name, value] : headers) head += name + ": " + value + "\r\n";
  if (body_size > 0 || method == "POST" || method == "PUT" || method == "PATCH")
    head += fmt::format("Content-Length: {}\r\n", body_size);
  return head + "\r\n";
}

bool HasHeader(const Headers& headers, std::string_view lower_case_name) {
  for (const auto& [name, value] : headers) {
    std::string lower = name;
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lower == lower_case_name) return true;
  }
  return false;
}

// ---- Hostile bytes ----------------------------------------------------------------------------

template <typename T>
void Put(std::string& bytes, size_t offset, T value) {
  std::memcpy(bytes.data() + offset, &value, sizeof(T));
}

template <typename T>
std::string Raw(const std::vector<T>& values) {
  return std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

// NIfTI-1 (nifti1.h): the byte offsets of the header fields the table bends.
constexpr size_t kDim = 40;         // int16 dim[8]
constexpr size_t kDatatype = 70;    // int16
constexpr size_t kBitpix = 72;      // int16
constexpr size_t kPixdim = 76;      // float pixdim[8]
constexpr size_t kVoxOffset = 108;  // float
constexpr size_t kSclSlope = 112;   // float
constexpr size_t kXyztUnits = 123;  // char
constexpr size_t kQformCode = 252;  // int16
constexpr size_t kSformCode = 254;  // int16
constexpr size_t kSrowX = 280;      // float srow_x[4], then srow_y, srow_z
constexpr size_t kMagic = 344;      // "n+1\0" (single file) or "ni1\0" (a .hdr/.img pair)
constexpr size_t kNiftiData = 352;  // the voxels of a single file, after the extension flag
constexpr int16_t kUInt8 = 2, kFloat32 = 16, kComplex64 = 32, kFloat64 = 64;

// A NIfTI-1 single file (.nii): 1 mm voxels (or `spacing`) on the scanner axes via the sform,
// `voxels` from byte 352.
std::string Nifti1(const std::array<int, 3>& dims, int16_t datatype, int16_t bitpix,
                   std::string_view voxels, float spacing = 1.0f) {
  std::string b(kNiftiData, '\0');
  Put<int32_t>(b, 0, 348);  // sizeof_hdr
  const std::array<int, 8> dim = {3, dims[0], dims[1], dims[2], 1, 1, 1, 1};
  for (size_t i = 0; i < dim.size(); ++i)
    Put<int16_t>(b, kDim + 2 * i, static_cast<int16_t>(dim[i]));
  Put<int16_t>(b, kDatatype, datatype);
  Put<int16_t>(b, kBitpix, bitpix);
  const std::array<float, 8> pixdim = {1.0f, spacing, spacing, spacing, 1.0f, 0, 0, 0};
  for (size_t i = 0; i < pixdim.size(); ++i) Put<float>(b, kPixdim + 4 * i, pixdim[i]);
  Put<float>(b, kVoxOffset, static_cast<float>(kNiftiData));
  Put<float>(b, kSclSlope, 1.0f);
  b[kXyztUnits] = 2;  // NIFTI_UNITS_MM
  Put<int16_t>(b, kQformCode, 0);
  Put<int16_t>(b, kSformCode, 1);  // NIFTI_XFORM_SCANNER_ANAT: srow_x/y/z place the voxels
  for (size_t r = 0; r < 3; ++r) {
    for (size_t c = 0; c < 4; ++c) Put<float>(b, kSrowX + 16 * r + 4 * c, r == c ? spacing : 0.0f);
  }
  std::memcpy(b.data() + kMagic, "n+1", 4);
  b.append(voxels);
  return b;
}

int64_t VoxelCount(const std::array<int, 3>& dims) {
  return int64_t{dims[0]} * dims[1] * dims[2];
}

// A label map's values: MC2 (label 4 by default) in a small block, background elsewhere.
template <typename T>
std::vector<T> LabelValues(const std::array<int, 3>& dims, T label = T(4)) {
  std::vector<T> v(static_cast<size_t>(VoxelCount(dims)), T(0));
  for (int k = 2; k < std::min(dims[2] - 2, 7); ++k)
    for (int j = 2; j < std::min(dims[1] - 2, 7); ++j)
      for (int i = 2; i < std::min(dims[0] - 2, 7); ++i)
        v[static_cast<size_t>((int64_t{k} * dims[1] + j) * dims[0] + i)] = label;
  return v;
}

// Grey values of an image: finite, varied.
std::vector<float> GreyValues(const std::array<int, 3>& dims) {
  std::vector<float> v(static_cast<size_t>(VoxelCount(dims)));
  for (size_t i = 0; i < v.size(); ++i) v[i] = 100.0f + static_cast<float>(i % 17);
  return v;
}

std::string LabelsNii(const std::array<int, 3>& dims, uint8_t label = 4) {
  return Nifti1(dims, kUInt8, 8, Raw(LabelValues<uint8_t>(dims, label)));
}

// A gzip file (RFC 1952) of `prefix` and then `zeros` zero bytes, compressed as it streams
// (deflate's ratio tops out near 1032:1: a GiB of zeros takes about a MiB).
std::string Gzip(std::string_view prefix, uint64_t zeros = 0) {
  z_stream z{};
  if (deflateInit2(&z, 9, Z_DEFLATED, 15 + 16, 9, Z_RLE) != Z_OK)
    throw std::runtime_error("deflateInit2");
  std::string out;
  std::vector<unsigned char> buffer(1 << 16);
  const std::vector<unsigned char> chunk(1 << 20, 0);
  const auto pump = [&](const void* data, size_t n, int flush) {
    z.next_in = const_cast<Bytef*>(static_cast<const Bytef*>(data));
    z.avail_in = static_cast<uInt>(n);
    do {  // with Z_FINISH, output space left over means the stream has ended
      z.next_out = buffer.data();
      z.avail_out = static_cast<uInt>(buffer.size());
      if (deflate(&z, flush) == Z_STREAM_ERROR) throw std::runtime_error("deflate");
      out.append(reinterpret_cast<const char*>(buffer.data()), buffer.size() - z.avail_out);
    } while (z.avail_out == 0);
  };
  pump(prefix.data(), prefix.size(), Z_NO_FLUSH);
  for (uint64_t left = zeros; left > 0;) {
    const size_t n = static_cast<size_t>(std::min<uint64_t>(left, chunk.size()));
    pump(chunk.data(), n, Z_NO_FLUSH);
    left -= n;
  }
  pump(nullptr, 0, Z_FINISH);
  deflateEnd(&z);
  return out;
}

// The fields of an NRRD header with attached data: a 3-D volume of 1 mm voxels in LPS.
std::string NrrdFields(const std::string& type, const std::string& sizes,
                       const std::string& encoding) {
  return fmt::format(
      "type: {}\ndimension: 3\nspace: left-posterior-superior\nsizes: {}\n"
      "space directions: (1,0,0) (0,1,0) (0,0,1)\nkinds: domain domain domain\n"
      "endian: little\nencoding: {}\nspace origin: (0,0,0)\n",
      type, sizes, encoding);
}

// magic, fields, the blank line that ends the header, the data.
std::string Nrrd(const std::string& fields, std::string_view data) {
  return "NRRD0004\n" + fields + "\n" + std::string(data);
}

// A detached header (.nhdr): the data is "elsewhere", named by `data_file_line`; `comments`
// come first.
std::string DetachedNrrd(const std::string& data_file_line, const std::string& comments = "") {
  return "NRRD0004\n" + comments + NrrdFields("uint8", "4 4 4", "raw") + data_file_line + "\n";
}

// multipart/form-data (RFC 7578) as the web form sends it.
const std::string kBoundary = "----handkinBadInput7MA4YWxkTrZu0gW";
std::string FormPart(const std::string& name, const std::string& filename,
                     const std::string& bytes) {
  std::string p = "--" + kBoundary + "\r\nContent-Disposition: form-data; name=\"" + name + "\"";
  if (!filename.empty())
    p += "; filename=\"" + filename + "\"\r\nContent-Type: application/octet-stream";
  return p + "\r\n\r\n" + bytes + "\r\n";
}
std::string FormEnd() {
  return "--" + kBoundary + "--\r\n";
}

// n arrays nested in each other: "[[[...]]]".
std::string Nested(size_t n) {
  return std::string(n, '[') + std::string(n, ']');
}

// Motion capture as OpenSim's TRC: PP2's three markers over three frames, valid, so that
// a row about the query is about the query alone.
const std::string kTrc =
    "PathFileType\t4\t(X/Y/Z)\tok.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
    "OrigNumFrames\n"
    "100.00\t100.00\t3\t3\tmm\t100.00\t1\t3\n"
    "Frame#\tTime\tPP2_1\t\t\tPP2_2\t\t\tPP2_3\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\n"
    "\n"
    "1\t0.00\t0\t0\t0\t10\t0\t0\t0\t10\t0\n"
    "2\t0.01\t0\t0\t0\t10\t0\t0\t0\t10\t0\n"
    "3\t0.02\t0\t0\t0\t0\t10\t0\t-10\t0\t0\n";

// ---- The data directory, read behind the server's back ---------------------------------------

// The server's database (DATA/handkin.db: SqliteBackend::DatabasePath), opened read-only.
class ReadOnlyDb {
 public:
  explicit ReadOnlyDb(const std::string& path) {
    if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
      sqlite3_close(db_);
      db_ = nullptr;
      return;
    }
    sqlite3_busy_timeout(db_, 5000);
  }
  ~ReadOnlyDb() { sqlite3_close(db_); }
  ReadOnlyDb(const ReadOnlyDb&) = delete;
  ReadOnlyDb& operator=(const ReadOnlyDb&) = delete;

  // The first column of the first row as an integer; -1 when the query fails.
  int64_t Int(const std::string& sql) const {
    if (!db_) return -1;
    sqlite3_stmt* s = nullptr;
    int64_t out = -1;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW) {
      out = sqlite3_column_int64(s, 0);
    }
    sqlite3_finalize(s);
    return out;
  }

 private:
  sqlite3* db_ = nullptr;
};

// Every file under `dir` (relative name) with its size.
std::map<std::string, uintmax_t> FilesUnder(const std::string& dir) {
  std::map<std::string, uintmax_t> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file(ec)) out[fs::relative(it->path(), dir).string()] = it->file_size(ec);
  }
  return out;
}

// ---- The fixture ------------------------------------------------------------------------------

enum class As { kAlice, kBob, kNobody };  // whose bearer token goes with a request

// One kind of bad input and the answer it must get. Designated initializers name the fields
// a row needs; the rest keep these defaults.
struct Row {
  std::string name;        // what kind of bad input (printed on failure)
  std::string method;      // GET, PUT, ...
  std::string target;      // path and query, sent byte for byte
  Headers headers;         // besides Host, Connection, Content-Length and Authorization
  std::string body;        // the body's bytes...
  std::string body_file;   // ...or a file's
  int status = 0;          // the HTTP status
  std::string reason;      // the problem's type is kProblemBase + reason
  As as = As::kAlice;      // kNobody: no Authorization, unless `headers` has one
  std::string raw;         // sent instead of a request made of the fields above
  double max_seconds = 0;  // the answer must come faster than this (0: the client's deadline)
  std::vector<std::string> detail_has;  // the problem's detail contains these
  std::vector<std::string> gone;        // targets that must answer 404 afterwards
};

// What the service has accepted: it may not change while bad input is refused.
struct Snapshot {
  std::map<std::string, uintmax_t> files;        // DATA/files: name -> size
  std::map<std::string, std::string> documents;  // GET target -> "status body"
  std::map<std::string, int64_t> rows;           // table -> COUNT(*)
};

class BadInput : public ::testing::Test {
 protected:
  static void TearDownTestSuite() {
    delete phantom_;
    phantom_ = nullptr;
  }

  // A small phantom, made on first use: p00 (the reference), p01 and p02 of the middle
  // finger's first three bones at 0.6 mm, each posture on its own grid.
  static std::string PhantomFile(const std::string& name) {
    if (!phantom_) {
      auto dir = std::make_unique<testing::TempDir>();
      const auto r = testing::RunHandkin(
          "phantom --quiet --postures 2 --voxel 0.6 --seed 2 --bones MC3,PP3,PM3 --no-mocap "
          "--out " +
          dir->File("h"));
      if (r.exit_code != 0) throw std::runtime_error("handkin phantom failed: " + r.err);
      phantom_ = dir.release();
    }
    return phantom_->File("h/" + name);
  }

  void SetUp() override {
    data_ = dir_.File("data");
    alice_ = testing::AddUser(data_, "alice");
    bob_ = testing::AddUser(data_, "bob");
  }

  void StartServer(const std::string& extra_args = "") {
    server_args_ = extra_args;
    server_ = std::make_unique<testing::ServerProcess>(data_, extra_args);
  }

  // A request with `token` as bearer (none if empty).
  Answer Call(const std::string& method, const std::string& target, const std::string& token,
              const std::string& body = "", const std::string& content_type = "application/json",
              double timeout_seconds = 60) const {
    Headers h;
    if (!token.empty()) h.emplace_back("Authorization", "Bearer " + token);
    if (!body.empty()) h.emplace_back("Content-Type", content_type);
    return Send(method, target, h, body, timeout_seconds);
  }

  Answer Send(const std::string& method, const std::string& target, Headers headers,
              const std::string& body, double timeout_seconds = 60) const {
    const bool expect = body.size() > kExpectContinueAbove;
    if (expect) headers.emplace_back("Expect", "100-continue");
    return Exchange(server_->port(), RequestHead(method, target, headers, body.size()), body,
                    expect, timeout_seconds);
  }

  Answer Upload(const std::string& target, const std::string& token,
                const std::string& bytes) const {
    return Call("PUT", target, token, bytes, "application/octet-stream");
  }

  std::string CreateHand(const std::string& token, const std::string& name) const {
    const Answer a = Call("POST", "/v1/hands", token,
                          nlohmann::json{{"name", name}, {"reference_posture", "p00"}}.dump());
    EXPECT_EQ(a.status, 201) << a.body;
    const nlohmann::json j = a.Json();
    return j.is_object() && j.contains("id") && j["id"].is_string() ? j["id"].get<std::string>()
                                                                    : "";
  }

  std::string DbPath() const { return data_ + "/handkin.db"; }

  // Until no job is queued or running (ingest jobs follow every accepted upload).
  bool WaitForJobs(double seconds) const {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(seconds));
    while (Clock::now() < until) {
      if (ReadOnlyDb(DbPath()).Int(
              "SELECT COUNT(*) FROM jobs WHERE state IN ('queued', 'running')") == 0)
        return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  bool Alive() const { return Call("GET", "/healthz", "", "", "", 5).status == 200; }

  // Names left in DATA/tmp, given a second to go (a handler may remove its file just after
  // it has answered).
  std::vector<std::string> TempLeftovers() const {
    std::vector<std::string> left;
    for (int i = 0; i < 20; ++i) {
      left.clear();
      for (const auto& [name, size] : FilesUnder(data_ + "/tmp")) left.push_back(name);
      std::error_code ec;
      if (left.empty() && fs::is_empty(data_ + "/tmp", ec)) return left;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (left.empty()) left.push_back("(a directory)");
    return left;
  }

  testing::TempDir dir_;  // first, so that it is removed after the server has stopped
  std::string data_, alice_, bob_, server_args_;
  std::unique_ptr<testing::ServerProcess> server_;
  static testing::TempDir* phantom_;
};
testing::TempDir* BadInput::phantom_ = nullptr;

// ---- The table --------------------------------------------------------------------------------

class BadInputTable : public BadInput {
 protected:
  void SetUp() override {
    BadInput::SetUp();
    // The memory budget of one volume is small here (the default is 4096 MiB), so that the
    // "too large" rows need only headers and a 1 MiB bomb, not gigabytes.
    StartServer("--max-volume-mb 64");
    hand_ = CreateHand(alice_, "alice's hand");
    bob_hand_ = CreateHand(bob_, "bob's hand");
    ASSERT_FALSE(hand_.empty());
    ASSERT_FALSE(bob_hand_.empty());
    for (const char* kind : {"labels", "image"}) {
      const Answer a =
          Upload(H() + "/postures/p00/" + kind, alice_,
                 testing::ReadFile(PhantomFile(std::string("p00_") + kind + ".nii.gz")));
      ASSERT_EQ(a.status, 200) << kind << ": " << a.body;
    }
    ASSERT_TRUE(WaitForJobs(180)) << "the uploads' ingest jobs did not finish";
    // Nothing a problem says may show where the data lives, the database's statements or
    // another file's bytes.
    forbidden_ = {fs::absolute(data_).string(), (fs::temp_directory_path() / "handkin-").string(),
                  "root:", "SELECT ", "INSERT "};
    std::error_code ec;
    const std::string canonical = fs::canonical(data_, ec).string();
    if (!ec && canonical != forbidden_.front()) forbidden_.push_back(canonical);
  }

  std::string H() const { return "/v1/hands/" + hand_; }

  Snapshot Take() const {
    Snapshot s;
    s.files = FilesUnder(data_ + "/files");
    const std::vector<std::pair<std::string, std::string>> documents = {
        {H(), alice_},
        {H() + "/postures", alice_},
        {"/v1/hands", alice_},
        {"/v1/hands", bob_},
    };
    for (const auto& [target, token] : documents) {
      const Answer a = Call("GET", target, token);
      const nlohmann::json j = a.Json();  // compared as JSON, not as text
      s.documents[target + (token == bob_ ? " (bob)" : "")] =
          fmt::format("{} {}", a.status, j.is_discarded() ? a.body : j.dump());
    }
    const ReadOnlyDb db(DbPath());
    for (const char* table : {"hands", "postures", "files", "poses", "models", "mocap", "jobs"})
      s.rows[table] = db.Int(fmt::format("SELECT COUNT(*) FROM {}", table));
    return s;
  }

  static void ExpectSame(const Snapshot& before, const Snapshot& after) {
    EXPECT_EQ(after.files, before.files) << "DATA/files changed";
    for (const auto& [target, document] : before.documents) {
      const auto it = after.documents.find(target);
      EXPECT_TRUE(it != after.documents.end() && it->second == document)
          << "GET " << target << " changed\n  before: " << Printable(document, 600)
          << "\n  after:  "
          << (it == after.documents.end() ? "(missing)" : Printable(it->second, 600));
    }
    EXPECT_EQ(after.rows, before.rows) << "database rows changed";
  }

  Answer SendRow(const Row& row) const {
    if (!row.raw.empty()) return Exchange(server_->port(), row.raw, "", false);
    Headers headers;
    if (!HasHeader(row.headers, "authorization")) {
      if (row.as == As::kAlice) headers.emplace_back("Authorization", "Bearer " + alice_);
      if (row.as == As::kBob) headers.emplace_back("Authorization", "Bearer " + bob_);
    }
    headers.insert(headers.end(), row.headers.begin(), row.headers.end());
    const std::string body = row.body_file.empty() ? row.body : testing::ReadFile(row.body_file);
    if (!body.empty() && !HasHeader(headers, "content-type")) {
      const bool json = row.method == "POST" || row.target.find("/poses/") != std::string::npos;
      headers.emplace_back("Content-Type", json ? "application/json" : "application/octet-stream");
    }
    return Send(row.method, row.target, headers, body);
  }

  std::string Summary(const Row& row, const Answer& a) const {
    const std::string request = row.raw.empty() ? row.method + " " + Printable(row.target, 100)
                                                : "raw " + Printable(row.raw, 60);
    return fmt::format("{}: {} -> {} {}{}", row.name, request, a.status, Printable(a.body, 300),
                       a.failure.empty() ? "" : " [" + a.failure + "]");
  }

  // The answer of a row that must be refused.
  void ExpectProblem(const Row& row, const Answer& a) const {
    EXPECT_EQ(a.status, row.status);
    EXPECT_EQ(a.Header("content-type"), "application/problem+json");
    EXPECT_TRUE(IsUtf8(a.body)) << "the answer is not valid UTF-8";
    const nlohmann::json j = a.Json();
    ASSERT_TRUE(j.is_object()) << "the answer is not a JSON object";
    const auto text = [&](const char* key) {
      return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
    };
    EXPECT_EQ(ProblemType(a), std::string(kProblemBase) + row.reason);
    EXPECT_TRUE(j.contains("status") && j["status"].is_number_integer() &&
                j["status"].get<int>() == row.status)
        << "the problem's status is not the HTTP status";
    const std::string detail = text("detail");
    for (const std::string& s : row.detail_has)
      EXPECT_NE(detail.find(s), std::string::npos) << "the detail does not say " << s;
    for (const std::string& s : forbidden_)
      EXPECT_EQ(a.body.find(s), std::string::npos) << "the answer shows " << Printable(s);
    if (row.status == 401) {
      EXPECT_EQ(a.Header("www-authenticate").rfind("Bearer", 0), 0u) << "no WWW-Authenticate";
    }
    if (row.status == 405) {
      EXPECT_FALSE(a.Header("allow").empty()) << "405 without Allow";
    }
    if (row.max_seconds > 0) {
      EXPECT_LT(a.seconds, row.max_seconds) << "answered too slowly";
    }
  }

  // Runs one row and checks everything around it; `baseline` is what must not change. False
  // when the table cannot go on (a server that cannot be restarted).
  bool Walk(const Row& row, Snapshot& baseline, std::vector<std::string>& failed) {
    SCOPED_TRACE(row.name);
    const int failures_before = FailureCount();
    const Answer a = SendRow(row);
    SCOPED_TRACE(Summary(row, a));
    if (row.reason.empty()) {  // a request that must succeed
      EXPECT_EQ(a.status, row.status);
      EXPECT_TRUE(IsUtf8(a.body)) << "the answer is not valid UTF-8";
    } else {
      ExpectProblem(row, a);
    }
    if (!Alive()) {
      ADD_FAILURE() << "the server no longer answers GET /healthz; restarting it";
      if (++restarts_ > 5) return false;
      server_->Kill();
      server_ = std::make_unique<testing::ServerProcess>(data_, server_args_);
    }
    const std::vector<std::string> left = TempLeftovers();
    EXPECT_TRUE(left.empty()) << "DATA/tmp keeps " << ::testing::PrintToString(left);
    for (const std::string& target : row.gone) {
      const Answer g = Call("GET", target, alice_);
      EXPECT_EQ(g.status, 404) << "GET " << target << " after the row: " << Printable(g.body);
    }
    ExpectSame(baseline, Take());
    if (FailureCount() > failures_before) {
      failed.push_back(row.name);
      // Judge the next rows on their own: what this one changed is the new baseline.
      WaitForJobs(10);
      baseline = Take();
    }
    return true;
  }

  static int FailureCount() {
    return ::testing::UnitTest::GetInstance()->current_test_info()->result()->total_part_count();
  }

  std::vector<Row> BadRows() const;
  std::vector<Row> GoodRows() const;

  std::string hand_, bob_hand_;
  std::vector<std::string> forbidden_;
  int restarts_ = 0;
};

std::vector<Row> BadInputTable::BadRows() const {
  const std::string h = H();
  const std::string labels00 = h + "/postures/p00/labels";  // the stored reference posture
  const std::string image00 = h + "/postures/p00/image";
  const std::string image07 = h + "/postures/p07/image";    // postures that do not exist: a
  const std::string labels08 = h + "/postures/p08/labels";  // refused file must not make them
  const std::string form = h + "/postures";
  const std::string mocap = h + "/mocap";
  const std::string registrations = h + "/registrations";
  const std::string models = h + "/models";
  const std::string review = h + "/poses/p01/MC2";
  const std::string p00_labels = PhantomFile("p00_labels.nii.gz");
  const std::string p00_labels_bytes = testing::ReadFile(p00_labels);
  const std::string multipart = "multipart/form-data; boundary=" + kBoundary;
  const std::string garbage(400, 'x');

  // Volumes bent one field at a time from a valid 16^3 label map or image.
  const std::array<int, 3> d16 = {16, 16, 16};
  const std::string good_labels = LabelsNii(d16);
  const auto bent = [](std::string bytes, const std::function<void(std::string&)>& bend) {
    bend(bytes);
    return bytes;
  };
  std::vector<float> nan_grey = GreyValues(d16), inf_grey = GreyValues(d16);
  nan_grey[1000] = std::numeric_limits<float>::quiet_NaN();
  inf_grey[1000] = std::numeric_limits<float>::infinity();
  std::vector<float> nan_labels = LabelValues<float>(d16), half_labels = LabelValues<float>(d16);
  nan_labels[1000] = std::numeric_limits<float>::quiet_NaN();
  half_labels[1000] = 0.5f;
  const std::string segments_8 = NrrdFields("uint8", "8 8 8", "raw");
  const std::string comments_9k = [] {
    std::string c;
    while (c.size() < 9 * 1024) c += "# " + std::string(61, '#') + "\n";
    return c;
  }();
  const std::string p01_labels_gz = testing::ReadFile(PhantomFile("p01_labels.nii.gz"));

  // A row takes one to four lines, its fields in the order of Row's declaration.
  // clang-format off
  return {
      // ---- Authentication and ownership ------------------------------------------------------
      {.name = "no token", .method = "GET", .target = "/v1/hands", .status = 401,
       .reason = "token-missing", .as = As::kNobody},
      // reason from server/store/user_store.cc (UserStore::Authenticate)
      {.name = "an unknown token", .method = "GET", .target = h,
       .headers = {{"Authorization", "Bearer hk_" + std::string(64, '0')}}, .status = 401,
       .reason = "token-invalid", .as = As::kNobody},
      // reason from api/routes/route_table.cc (Authenticate)
      {.name = "another authentication scheme", .method = "GET", .target = h,
       .headers = {{"Authorization", "Basic YWxpY2U6c2VjcmV0"}}, .status = 401,
       .reason = "token-invalid", .as = As::kNobody},
      {.name = "the scheme without a token", .method = "GET", .target = h,
       .headers = {{"Authorization", "Bearer"}}, .status = 401, .reason = "token-invalid",
       .as = As::kNobody},
      {.name = "an upload without a token", .method = "PUT", .target = labels00,
       .body_file = p00_labels, .status = 401, .reason = "token-missing", .as = As::kNobody},
      {.name = "a registration without a token", .method = "POST", .target = registrations,
       .body = "{}", .status = 401, .reason = "token-missing", .as = As::kNobody},
      {.name = "another user reads the hand", .method = "GET", .target = h, .status = 404,
       .reason = "hand-not-found", .as = As::kBob},
      {.name = "another user deletes the hand", .method = "DELETE", .target = h, .status = 404,
       .reason = "hand-not-found", .as = As::kBob},
      {.name = "another user uploads labels", .method = "PUT", .target = labels00,
       .body_file = p00_labels, .status = 404, .reason = "hand-not-found", .as = As::kBob},
      {.name = "another user lists the postures", .method = "GET", .target = form, .status = 404,
       .reason = "hand-not-found", .as = As::kBob},
      {.name = "another user starts a registration", .method = "POST", .target = registrations,
       .body = "{}", .status = 404, .reason = "hand-not-found", .as = As::kBob},
      {.name = "another user fits a model", .method = "POST", .target = models, .body = "{}",
       .status = 404, .reason = "hand-not-found", .as = As::kBob},
      {.name = "another user uploads motion capture", .method = "PUT", .target = mocap,
       .body = kTrc, .status = 404, .reason = "hand-not-found", .as = As::kBob},
      {.name = "another user posts the web form", .method = "POST", .target = form,
       .headers = {{"Content-Type", multipart}},
       .body = FormPart("posture", "", "p09") +
               FormPart("labels", "p09_labels.nii.gz", p00_labels_bytes) + FormEnd(),
       .status = 404, .reason = "hand-not-found", .as = As::kBob, .gone = {form + "/p09"}},
      {.name = "another user reviews a pose", .method = "PUT", .target = review,
       .body = R"({"discard": true})", .status = 404, .reason = "hand-not-found", .as = As::kBob},
      {.name = "an upload to another user's hand", .method = "PUT",
       .target = "/v1/hands/" + bob_hand_ + "/postures/p00/labels", .body_file = p00_labels,
       .status = 404, .reason = "hand-not-found"},

      // ---- Routes and methods ----------------------------------------------------------------
      {.name = "an unknown route", .method = "GET", .target = "/v1/nowhere", .status = 404,
       .reason = "route-not-found"},
      {.name = "a trailing slash", .method = "GET", .target = "/v1/hands/", .status = 404,
       .reason = "route-not-found"},
      {.name = "a segment too many", .method = "GET", .target = labels00 + "/more", .status = 404,
       .reason = "route-not-found"},
      {.name = "PATCH on the hands", .method = "PATCH", .target = "/v1/hands", .body = "{}",
       .status = 405, .reason = "method-not-allowed"},
      {.name = "POST on the health check", .method = "POST", .target = "/healthz", .status = 405,
       .reason = "method-not-allowed"},
      {.name = "DELETE on a posture", .method = "DELETE", .target = form + "/p00", .status = 405,
       .reason = "method-not-allowed"},
      {.name = "GET on an image upload", .method = "GET", .target = image00, .status = 405,
       .reason = "method-not-allowed"},
      {.name = "PUT on a job", .method = "PUT", .target = "/v1/jobs/nope", .body = "{}",
       .status = 405, .reason = "method-not-allowed"},

      // ---- Not quite HTTP (reason from server/http/http_server.cc) ---------------------------
      {.name = "a request that is not HTTP", .status = 400, .reason = "http-malformed",
       .raw = "HELLO THERE\r\n\r\n"},
      {.name = "a Content-Length that is not a number", .status = 400,
       .reason = "http-malformed",
       .raw = "POST /v1/hands HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + alice_ +
              "\r\nContent-Length: abc\r\nConnection: close\r\n\r\n{}"},
      // Today the connection is closed without an answer.
      {.name = "a bad chunk size in a JSON body", .status = 400, .reason = "http-malformed",
       .raw = "POST /v1/hands HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + alice_ +
              "\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n"
              "Connection: close\r\n\r\nzz\r\n{}\r\n0\r\n\r\n"},
      {.name = "a bad chunk size in an upload", .status = 400, .reason = "http-malformed",
       .raw = "PUT " + labels08 + " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " +
              alice_ +
              "\r\nTransfer-Encoding: chunked\r\nConnection: close\r\n\r\n"
              "-5\r\nNRRD0004\r\n0\r\n\r\n"},
      {.name = "headers over 16 KiB", .method = "GET", .target = "/v1/hands",
       .headers = {{"X-Padding", std::string(20000, 'a')}}, .status = 431,
       .reason = "headers-too-large"},
      // 1.5 MiB of JSON: over the 1 MiB limit of JSON bodies (HttpServerOptions::body_limit)
      {.name = "a JSON body over the limit", .method = "POST", .target = "/v1/hands",
       .body = R"({"name": "x", "description": ")" + std::string(3 << 19, 'd') + "\"}",
       .status = 413, .reason = "body-too-large"},

      // ---- JSON bodies -----------------------------------------------------------------------
      {.name = "malformed JSON", .method = "POST", .target = "/v1/hands", .body = "{not json",
       .status = 400, .reason = "json-malformed"},
      {.name = "a JSON array for an object", .method = "POST", .target = models,
       .body = "[1, 2]", .status = 400, .reason = "json-malformed"},
      {.name = "a JSON string for an object", .method = "POST", .target = "/v1/hands",
       .body = R"("a hand")", .status = 400, .reason = "json-malformed"},
      // Found by an attacker after the first fixes: a number beyond double was a 500.
      {.name = "a number beyond double (1e400)", .method = "POST", .target = "/v1/hands",
       .body = R"({"name": "x", "n": 1e400})", .status = 400, .reason = "json-malformed"},
      {.name = "a description of 100 kB", .method = "POST", .target = "/v1/hands",
       .body = R"({"name": "x", "description": ")" + std::string(100000, 'd') + "\"}",
       .status = 400, .reason = "hand-invalid"},
      {.name = "an unknown preset of 500 kB (echoed bounded)", .method = "POST", .target = models,
       .body = R"({"preset": ")" + std::string(500000, 'p') + "\"}", .status = 400,
       .reason = "preset-unknown"},
      {.name = "JSON with trailing bytes", .method = "POST", .target = "/v1/hands",
       .body = R"({"name": "x"} {"name": "y"})", .status = 400, .reason = "json-malformed"},
      {.name = "JSON with invalid UTF-8", .method = "POST", .target = "/v1/hands",
       .body = "{\"name\": \"\xff\xfe\"}", .status = 400, .reason = "json-malformed"},
      {.name = "100,000 nested arrays in joint_types", .method = "POST", .target = models,
       .body = R"({"joint_types": {"XYZ": )" + Nested(100000) + "}}", .status = 400,
       .reason = "json-too-deep"},
      // 1,000,007 bytes: under the 1 MiB body limit, so it is the parser that refuses it.
      {.name = "500,000 nested arrays", .method = "POST", .target = models,
       .body = R"({"x": )" + Nested(500000) + "}", .status = 400, .reason = "json-too-deep"},
      {.name = "65 nested arrays", .method = "POST", .target = models,
       .body = R"({"x": )" + Nested(65) + "}", .status = 400, .reason = "json-too-deep"},
      // core/io/json_parse.h: at most kMaxJsonDepth (64) levels of arrays and objects.
      {.name = "65 levels (an object and 64 arrays)", .method = "POST", .target = models,
       .body = R"({"x": )" + Nested(64) + "}", .status = 400, .reason = "json-too-deep"},
      // 64 levels are parsed; the body is then no review (reason from core/io/pose_json.cc,
      // PoseReviewFromJson, which the route runs before the pose is looked up)
      {.name = "64 levels are allowed", .method = "PUT", .target = review,
       .body = R"({"x": )" + Nested(63) + "}", .status = 400, .reason = "review-invalid"},
      // reasons from server/service/sqlite_backend.cc (CreateHand) and core/io/model_json.cc
      {.name = "a hand whose name is a number", .method = "POST", .target = "/v1/hands",
       .body = R"({"name": 5})", .status = 400, .reason = "hand-invalid"},
      {.name = "a hand name of 201 characters", .method = "POST", .target = "/v1/hands",
       .body = nlohmann::json{{"name", std::string(201, 'n')}}.dump(), .status = 400,
       .reason = "hand-invalid"},
      {.name = "a hand whose reference posture is ..", .method = "POST", .target = "/v1/hands",
       .body = R"({"name": "x", "reference_posture": ".."})", .status = 400,
       .reason = "posture-name-invalid"},
      {.name = "an unknown preset", .method = "POST", .target = models,
       .body = R"({"preset": "huge"})", .status = 400, .reason = "preset-unknown"},
      {.name = "an unknown joint", .method = "POST", .target = models,
       .body = R"({"joint_types": {"XY1": "1a"}})", .status = 400,
       .reason = "fit-options-invalid"},
      {.name = "bootstrap resamples of text", .method = "POST", .target = models,
       .body = R"({"bootstrap_resamples": "many"})", .status = 400,
       .reason = "fit-options-invalid"},
      {.name = "a million bootstrap resamples", .method = "POST", .target = models,
       .body = R"({"bootstrap_resamples": 1000000})", .status = 400,
       .reason = "fit-options-invalid"},
      {.name = "negative bootstrap resamples", .method = "POST", .target = models,
       .body = R"({"bootstrap_resamples": -1})", .status = 400,
       .reason = "fit-options-invalid"},
      {.name = "an unknown selection rule", .method = "POST", .target = models,
       .body = R"({"selection": "aic"})", .status = 400, .reason = "fit-options-invalid"},
      {.name = "an outlier test of text", .method = "POST", .target = models,
       .body = R"({"outlier_test": "yes"})", .status = 400, .reason = "fit-options-invalid"},
      {.name = "refine not a boolean", .method = "POST", .target = models,
       .body = R"({"refine": 1})", .status = 400, .reason = "fit-options-invalid"},
      {.name = "a source that is a number", .method = "POST", .target = models,
       .body = R"({"source": 5})", .status = 400, .reason = "fit-options-invalid"},
      {.name = "a fit without poses", .method = "POST", .target = models, .body = "{}",
       .status = 409, .reason = "poses-missing"},
      {.name = "a MoCap fit without motion capture", .method = "POST", .target = models,
       .body = R"({"source": "mocap"})", .status = 409, .reason = "poses-missing"},

      // ---- Registration parameters (ranges from api/requests.h) ------------------------------
      {.name = "repeats 2^31", .method = "POST", .target = registrations,
       .body = R"({"repeats": 2147483648})", .status = 400, .reason = "registration-invalid"},
      {.name = "repeats 10^9", .method = "POST", .target = registrations,
       .body = R"({"repeats": 1000000000})", .status = 400, .reason = "registration-invalid"},
      {.name = "repeats 0", .method = "POST", .target = registrations, .body = R"({"repeats": 0})",
       .status = 400, .reason = "registration-invalid"},
      {.name = "repeats -1", .method = "POST", .target = registrations,
       .body = R"({"repeats": -1})", .status = 400, .reason = "registration-invalid"},
      {.name = "repeats 1.5", .method = "POST", .target = registrations,
       .body = R"({"repeats": 1.5})", .status = 400, .reason = "registration-invalid"},
      {.name = "repeats as a string", .method = "POST", .target = registrations,
       .body = R"({"repeats": "10"})", .status = 400, .reason = "registration-invalid"},
      {.name = "repeats 10001 (over kMaxRepeats)", .method = "POST", .target = registrations,
       .body = R"({"repeats": 10001})", .status = 400, .reason = "registration-invalid"},
      {.name = "repeats beyond uint64", .method = "POST", .target = registrations,
       .body = R"({"repeats": 18446744073709551616})", .status = 400,
       .reason = "registration-invalid"},
      {.name = "seed -1", .method = "POST", .target = registrations, .body = R"({"seed": -1})",
       .status = 400, .reason = "registration-invalid"},
      {.name = "seed 1e300", .method = "POST", .target = registrations,
       .body = R"({"seed": 1e300})", .status = 400, .reason = "registration-invalid"},
      {.name = "seed 2^31 (over kMaxSeed)", .method = "POST", .target = registrations,
       .body = R"({"seed": 2147483648})", .status = 400, .reason = "registration-invalid"},
      // reason from api/requests.cc (RegistrationParams)
      {.name = "a reference posture that is a number", .method = "POST", .target = registrations,
       .body = R"({"reference_posture": 5})", .status = 400, .reason = "registration-invalid"},
      // reason from server/service/sqlite_backend.cc (StartRegistration)
      {.name = "a reference posture without labels", .method = "POST", .target = registrations,
       .body = R"({"reference_posture": "p99"})", .status = 409,
       .reason = "reference-posture-missing"},
      {.name = "malformed registration JSON", .method = "POST", .target = registrations,
       .body = R"({"repeats": )", .status = 400, .reason = "json-malformed"},

      // ---- Query parameters ------------------------------------------------------------------
      {.name = "page_size=0", .method = "GET", .target = "/v1/hands?page_size=0", .status = 400,
       .reason = "query-invalid"},
      {.name = "page_size=100000", .method = "GET", .target = "/v1/hands?page_size=100000",
       .status = 400, .reason = "query-invalid"},
      {.name = "page_token=-5", .method = "GET", .target = "/v1/hands?page_token=-5",
       .status = 400, .reason = "query-invalid"},
      {.name = "page_token=abc", .method = "GET", .target = "/v1/hands?page_token=abc",
       .status = 400, .reason = "query-invalid"},
      {.name = "page_size=%ff", .method = "GET", .target = "/v1/hands?page_size=%ff",
       .status = 400, .reason = "query-invalid"},
      {.name = "page_size=1e3", .method = "GET", .target = "/v1/hands?page_size=1e3",
       .status = 400, .reason = "query-invalid"},
      {.name = "page_size beyond int64", .method = "GET",
       .target = "/v1/hands?page_size=99999999999999999999", .status = 400,
       .reason = "query-invalid"},
      {.name = "postures: page_size=1001", .method = "GET", .target = form + "?page_size=1001",
       .status = 400, .reason = "query-invalid"},
      {.name = "poses: page_size=5001", .method = "GET", .target = h + "/poses?page_size=5001",
       .status = 400, .reason = "query-invalid"},
      {.name = "poses: page_token=abc", .method = "GET", .target = h + "/poses?page_token=abc",
       .status = 400, .reason = "query-invalid"},
      {.name = "labels: propagated=maybe", .method = "GET",
       .target = labels00 + "?propagated=maybe", .status = 400, .reason = "query-invalid"},
      // reason from server/service/sqlite_backend.cc (PostureLabelsFile)
      {.name = "the propagated labels of a segmented posture", .method = "GET",
       .target = labels00 + "?propagated=1", .status = 404,
       .reason = "propagated-labels-missing"},
      {.name = "the labels of a posture that does not exist", .method = "GET",
       .target = labels08 + "?propagated=1", .status = 404, .reason = "posture-not-found"},
      {.name = "report: format=%ff", .method = "GET", .target = "/v1/models/nope/report?format=%ff",
       .status = 400, .reason = "query-invalid"},

      // ---- Invalid UTF-8 that a problem would echo -------------------------------------------
      {.name = "hand %ff", .method = "GET", .target = "/v1/hands/%ff", .status = 404,
       .reason = "hand-not-found"},
      {.name = "model %ff", .method = "GET", .target = "/v1/models/%ff", .status = 404,
       .reason = "model-not-found"},
      {.name = "job %ff", .method = "GET", .target = "/v1/jobs/%ff", .status = 404,
       .reason = "job-not-found"},
      {.name = "cancel job %ff", .method = "DELETE", .target = "/v1/jobs/%ff", .status = 404,
       .reason = "job-not-found"},
      // reason from server/service/sqlite_backend.cc (GetPosture)
      {.name = "posture %ff", .method = "GET", .target = form + "/%ff", .status = 404,
       .reason = "posture-not-found"},
      {.name = "upload to posture %ff%fe", .method = "PUT", .target = form + "/%ff%fe/labels",
       .body_file = p00_labels, .status = 400, .reason = "posture-name-invalid"},
      {.name = "comparison with mocap=%ff", .method = "GET",
       .target = "/v1/models/nope/comparison?mocap=%ff", .status = 404,
       .reason = "model-not-found"},
      {.name = "report of model %ff", .method = "GET", .target = "/v1/models/%ff/report",
       .status = 404, .reason = "model-not-found"},
      {.name = "labels mapping MC1:%ff", .method = "PUT", .target = labels00 + "?labels=MC1:%ff",
       .body_file = p00_labels, .status = 400, .reason = "labels-mapping-invalid"},
      // reason from server/service/sqlite_backend.cc (ReviewPose)
      {.name = "review of posture %ff", .method = "PUT", .target = h + "/poses/%ff/MC3",
       .body = R"({"discard": true})", .status = 404, .reason = "pose-not-found"},

      // ---- Posture names ---------------------------------------------------------------------
      {.name = "posture .", .method = "PUT", .target = form + "/./labels",
       .body_file = p00_labels, .status = 400, .reason = "posture-name-invalid"},
      {.name = "posture ..", .method = "PUT", .target = form + "/../labels",
       .body_file = p00_labels, .status = 400, .reason = "posture-name-invalid"},
      {.name = "posture ...", .method = "PUT", .target = form + "/.../labels",
       .body_file = p00_labels, .status = 400, .reason = "posture-name-invalid"},
      {.name = "image of posture ..", .method = "PUT", .target = form + "/../image",
       .body_file = PhantomFile("p00_image.nii.gz"), .status = 400,
       .reason = "posture-name-invalid"},
      // A '+' in a path segment is a plus (RFC 3986), not a space: the name is refused as a+b.
      {.name = "posture a+b", .method = "PUT", .target = form + "/a+b/labels",
       .body_file = p00_labels, .status = 400, .reason = "posture-name-invalid",
       .detail_has = {"a+b"}},
      {.name = "posture %2E%2E", .method = "PUT", .target = form + "/%2E%2E/labels",
       .body_file = p00_labels, .status = 400, .reason = "posture-name-invalid"},
      {.name = "posture p%2F0 (a slash)", .method = "PUT", .target = form + "/p%2F0/labels",
       .body_file = p00_labels, .status = 400, .reason = "posture-name-invalid"},
      {.name = "posture p%000 (a NUL)", .method = "PUT", .target = form + "/p%000/labels",
       .body_file = p00_labels, .status = 400, .reason = "posture-name-invalid"},
      {.name = "a posture name of 65 characters", .method = "PUT",
       .target = form + "/" + std::string(65, 'p') + "/labels", .body_file = p00_labels,
       .status = 400, .reason = "posture-name-invalid"},

      // ---- NRRD naming its data elsewhere ----------------------------------------------------
      // As labels over the stored reference posture, and as the image of a new posture (where
      // today the file is stored); either way no file named by the upload may be opened.
      {.name = "labels: data file: ../handkin.db", .method = "PUT", .target = labels00,
       .body = DetachedNrrd("data file: ../handkin.db"), .status = 400,
       .reason = "volume-detached-data"},
      {.name = "labels: Data File: /etc/passwd", .method = "PUT", .target = labels00,
       .body = DetachedNrrd("Data File: /etc/passwd"), .status = 400,
       .reason = "volume-detached-data"},
      {.name = "labels: DATA FILE: LIST", .method = "PUT", .target = labels00,
       .body = DetachedNrrd("DATA FILE: LIST 3\n/etc/passwd"), .status = 400,
       .reason = "volume-detached-data"},
      {.name = "labels: datafile: x", .method = "PUT", .target = labels00,
       .body = DetachedNrrd("datafile: x"), .status = 400, .reason = "volume-detached-data"},
      {.name = "labels: data file: after 9 KiB of comments", .method = "PUT", .target = labels00,
       .body = DetachedNrrd("data file: /etc/passwd", comments_9k), .status = 400,
       .reason = "volume-detached-data"},
      {.name = "image: data file: ../handkin.db", .method = "PUT", .target = image07,
       .body = DetachedNrrd("data file: ../handkin.db"), .status = 400,
       .reason = "volume-detached-data"},
      {.name = "image: Data File: /etc/passwd", .method = "PUT", .target = image07,
       .body = DetachedNrrd("Data File: /etc/passwd"), .status = 400,
       .reason = "volume-detached-data"},
      {.name = "image: DATA FILE: LIST", .method = "PUT", .target = image07,
       .body = DetachedNrrd("DATA FILE: LIST 3\n/etc/passwd"), .status = 400,
       .reason = "volume-detached-data"},
      {.name = "image: datafile: x", .method = "PUT", .target = image07,
       .body = DetachedNrrd("datafile: x"), .status = 400, .reason = "volume-detached-data"},
      {.name = "image: data file: after 9 KiB of comments", .method = "PUT", .target = image07,
       .body = DetachedNrrd("data file: /etc/passwd", comments_9k), .status = 400,
       .reason = "volume-detached-data"},
      // Found by an attacker after the first fixes: teem ends a line at a lone CR and a C
      // string at a NUL, where a scan by '\n' saw a comment.
      {.name = "labels: data file after NUL and CR in a comment", .method = "PUT",
       .target = labels00,
       .body = DetachedNrrd(std::string("#x\0\rdata file: /etc/passwd", 27)), .status = 400,
       .reason = "volume-header-invalid"},
      {.name = "image: data file after a lone CR", .method = "PUT", .target = image07,
       .body = DetachedNrrd("#x\rdata file: /etc/passwd"), .status = 400,
       .reason = "volume-header-invalid"},
      // Found by the fuzzer: a long per-axis value smashed teem's stack (the server died).
      {.name = "labels: a 5 kB kinds field", .method = "PUT", .target = labels00,
       .body = "NRRD0004\n" + NrrdFields("uint8", "4 4 4", "raw") + "kinds: " +
               std::string(5000, 'x') + " domain domain\n\n" + std::string(64, '\1'),
       .status = 400, .reason = "volume-header-invalid"},
      {.name = "labels: 20,000 key/value lines (quadratic in teem)", .method = "PUT",
       .target = labels00,
       .body = [] {
         std::string keys;
         for (int i = 0; i < 20000; ++i) keys += fmt::format("k{:x}:=\n", i);
         return Nrrd(NrrdFields("uint8", "4 4 4", "raw") + keys, std::string(64, '\1'));
       }(),
       .status = 400, .reason = "volume-header-invalid"},
      {.name = "a NIfTI pair header (ni1)", .method = "PUT", .target = labels08,
       .body = bent(good_labels.substr(0, kNiftiData),
                    [](std::string& b) {
                      std::memcpy(b.data() + kMagic, "ni1", 4);
                      Put<float>(b, kVoxOffset, 0.0f);
                    }),
       .status = 400, .reason = "volume-detached-data"},

      // ---- NRRD encodings whose output the input does not bound ------------------------------
      {.name = "labels: encoding bzip2", .method = "PUT", .target = labels08,
       .body = Nrrd(NrrdFields("uint8", "8 8 8", "bzip2"), "BZh91AY&SY" + garbage),
       .status = 400, .reason = "volume-encoding-unsupported"},
      {.name = "labels: encoding zrl", .method = "PUT", .target = labels08,
       .body = Nrrd(NrrdFields("uint8", "8 8 8", "zrl"), garbage), .status = 400,
       .reason = "volume-encoding-unsupported"},
      {.name = "image: encoding bzip2", .method = "PUT", .target = image07,
       .body = Nrrd(NrrdFields("float", "8 8 8", "bzip2"), "BZh91AY&SY" + garbage),
       .status = 400, .reason = "volume-encoding-unsupported"},
      {.name = "image: encoding zrl", .method = "PUT", .target = image07,
       .body = Nrrd(NrrdFields("float", "8 8 8", "zrl"), garbage), .status = 400,
       .reason = "volume-encoding-unsupported"},

      // ---- Fewer bytes than promised ---------------------------------------------------------
      // 1290^3 voxels (2.1 GB as stored) are over this server's 64 MiB budget: refused on the
      // header, at once. (With a budget that admitted them, the answer would be
      // volume-truncated, as quickly.)
      {.name = "NRRD: 1290^3 voxels with 1.2 kB of gzip data", .method = "PUT",
       .target = labels08,
       .body = Nrrd(NrrdFields("uint8", "1290 1290 1290", "gzip"), Gzip("", 1200 * 1024)),
       .status = 400, .reason = "volume-too-large", .max_seconds = 2},
      // 200^3 voxels (8 MB, inside the budget) promised, 1.2 MB of zeros in 1.2 kB of gzip.
      {.name = "NRRD: 200^3 voxels with 1.2 kB of gzip data", .method = "PUT",
       .target = labels08,
       .body = Nrrd(NrrdFields("uint8", "200 200 200", "gzip"), Gzip("", 1200 * 1024)),
       .status = 400, .reason = "volume-truncated", .max_seconds = 2},
      {.name = "NRRD: raw data shorter than promised", .method = "PUT", .target = labels08,
       .body = Nrrd(NrrdFields("uint8", "32 32 32", "raw"), std::string(100, '\0')),
       .status = 400, .reason = "volume-truncated", .max_seconds = 2},
      {.name = "NIfTI: raw data shorter than promised", .method = "PUT", .target = labels08,
       .body = good_labels.substr(0, kNiftiData + 1000), .status = 400,
       .reason = "volume-truncated", .max_seconds = 2},
      {.name = "NIfTI: a .nii.gz cut in half", .method = "PUT", .target = labels08,
       .body = p01_labels_gz.substr(0, p01_labels_gz.size() / 2), .status = 400,
       .reason = "volume-truncated"},
      {.name = "NIfTI: a header cut at 200 bytes", .method = "PUT", .target = labels08,
       .body = good_labels.substr(0, 200), .status = 400, .reason = "volume-truncated"},

      // ---- More than the memory budget (--max-volume-mb 64) ----------------------------------
      {.name = "NRRD: float64 2048x2048x1024 (32 GiB)", .method = "PUT", .target = image07,
       .body = Nrrd(NrrdFields("double", "2048 2048 1024", "raw"), std::string(1024, '\0')),
       .status = 400, .reason = "volume-too-large", .max_seconds = 2},
      {.name = "NIfTI: float64 2048x2048x1024 (32 GiB)", .method = "PUT", .target = image07,
       .body = Nifti1({2048, 2048, 1024}, kFloat64, 64, std::string(1024, '\0')),
       .status = 400, .reason = "volume-too-large", .max_seconds = 2},
      {.name = "NRRD: a header for 100 MB", .method = "PUT", .target = labels08,
       .body = Nrrd(NrrdFields("uint8", "500 400 500", "raw"), std::string(1024, '\0')),
       .status = 400, .reason = "volume-too-large", .max_seconds = 2},
      {.name = "NIfTI: a header for 100 MB", .method = "PUT", .target = labels08,
       .body = Nifti1({500, 400, 500}, kUInt8, 8, std::string(1024, '\0')), .status = 400,
       .reason = "volume-too-large", .max_seconds = 2},
      // A GiB of zeros behind a NIfTI header, gzipped to about a MiB.
      {.name = "a .nii.gz decompression bomb", .method = "PUT", .target = labels08,
       .body = Gzip(Nifti1({1024, 1024, 1024}, kUInt8, 8, ""), uint64_t{1} << 30),
       .status = 400, .reason = "volume-too-large", .max_seconds = 5},
      {.name = "an NRRD gzip bomb", .method = "PUT", .target = image07,
       .body = Nrrd(NrrdFields("uint8", "1024 1024 1024", "gzip"), Gzip("", uint64_t{1} << 30)),
       .status = 400, .reason = "volume-too-large", .max_seconds = 5},

      // ---- NIfTI header fields ---------------------------------------------------------------
      {.name = "pixdim 1e-30", .method = "PUT", .target = labels08,
       .body = bent(good_labels, [](std::string& b) { Put<float>(b, kPixdim + 4, 1e-30f); }),
       .status = 400, .reason = "volume-spacing-invalid"},
      {.name = "pixdim NaN", .method = "PUT", .target = labels08,
       .body = bent(good_labels,
                    [](std::string& b) {
                      Put<float>(b, kPixdim + 8, std::numeric_limits<float>::quiet_NaN());
                    }),
       .status = 400, .reason = "volume-spacing-invalid"},
      // README's table: "zero, negative or non-finite spacing"
      {.name = "pixdim -1", .method = "PUT", .target = labels08,
       .body = bent(good_labels, [](std::string& b) { Put<float>(b, kPixdim + 12, -1.0f); }),
       .status = 400, .reason = "volume-spacing-invalid"},
      {.name = "vox_offset -1000", .method = "PUT", .target = labels08,
       .body = bent(good_labels, [](std::string& b) { Put<float>(b, kVoxOffset, -1000.0f); }),
       .status = 400, .reason = "volume-header-invalid"},
      {.name = "vox_offset NaN", .method = "PUT", .target = labels08,
       .body = bent(good_labels,
                    [](std::string& b) {
                      Put<float>(b, kVoxOffset, std::numeric_limits<float>::quiet_NaN());
                    }),
       .status = 400, .reason = "volume-header-invalid"},
      // reasons from core/volume/nifti_io.cc (CheckRawHeader, HeaderFromImage)
      {.name = "a dimension of size 0", .method = "PUT", .target = labels08,
       .body = bent(good_labels, [](std::string& b) { Put<int16_t>(b, kDim + 4, 0); }),
       .status = 400, .reason = "volume-header-invalid"},
      {.name = "a 2-D NIfTI", .method = "PUT", .target = labels08,
       .body = bent(good_labels, [](std::string& b) { Put<int16_t>(b, kDim, 2); }),
       .status = 400, .reason = "volume-not-3d"},
      {.name = "complex voxels", .method = "PUT", .target = image07,
       .body = Nifti1(d16, kComplex64, 64, std::string(16 * 16 * 16 * 8, '\0')), .status = 400,
       .reason = "volume-type-unsupported"},
      {.name = "no sform and no qform", .method = "PUT", .target = labels08,
       .body = bent(good_labels, [](std::string& b) { Put<int16_t>(b, kSformCode, 0); }),
       .status = 400, .reason = "volume-orientation-missing"},

      // ---- Voxel values ----------------------------------------------------------------------
      {.name = "NaN in a float32 image", .method = "PUT", .target = image07,
       .body = Nifti1(d16, kFloat32, 32, Raw(nan_grey)), .status = 400,
       .reason = "image-values-invalid"},
      {.name = "infinity in a float32 image", .method = "PUT", .target = image07,
       .body = Nifti1(d16, kFloat32, 32, Raw(inf_grey)), .status = 400,
       .reason = "image-values-invalid"},
      {.name = "NaN in a float32 label map", .method = "PUT", .target = labels08,
       .body = Nifti1(d16, kFloat32, 32, Raw(nan_labels)), .status = 400,
       .reason = "labels-not-integer"},
      {.name = "0.5 in a float32 label map", .method = "PUT", .target = labels08,
       .body = Nifti1(d16, kFloat32, 32, Raw(half_labels)), .status = 400,
       .reason = "labels-not-integer"},
      // reason from core/volume/volume_reader.cc (ReadLabelVolume)
      {.name = "a label value that is no bone", .method = "PUT", .target = labels08,
       .body = LabelsNii(d16, 200), .status = 400, .reason = "labels-unknown"},
      // only other structures: no bone left (reason from server/service/sqlite_backend.cc)
      {.name = "a label value that is no bone, other=background", .method = "PUT",
       .target = labels08 + "?other=background", .body = LabelsNii(d16, 200), .status = 400,
       .reason = "labels-missing"},
      // reasons from api/routes/posture_routes.cc (LabelSpecText), core/hand/label_mapping.cc
      {.name = "other=yes", .method = "PUT", .target = labels08 + "?other=yes",
       .body = LabelsNii(d16), .status = 400, .reason = "query-invalid"},
      {.name = "other twice in labels", .method = "PUT",
       .target = labels08 + "?labels=other%3Dbackground&other=refuse", .body = LabelsNii(d16),
       .status = 400, .reason = "labels-mapping-invalid"},
      {.name = "a Slicer segment named 0xFF 0xFE", .method = "PUT", .target = labels08,
       .body = Nrrd(segments_8 + "Segment0_Name:=\xff\xfe\nSegment0_LabelValue:=1\n",
                    Raw(LabelValues<uint8_t>({8, 8, 8}, 1))),
       .status = 400, .reason = "labels-unknown"},

      // ---- Not volumes at all (reasons from core/volume/volume_reader.cc, nifti_io.cc) -------
      {.name = "garbage bytes", .method = "PUT", .target = labels08, .body = garbage,
       .status = 400, .reason = "volume-wrong-magic"},
      {.name = "an Analyze 7.5 header", .method = "PUT", .target = labels08,
       .body = bent(good_labels, [](std::string& b) { std::memset(b.data() + kMagic, 0, 4); }),
       .status = 400, .reason = "volume-wrong-magic"},
      {.name = "a gzipped NRRD file", .method = "PUT", .target = labels08,
       .body = Gzip(Nrrd(segments_8, Raw(LabelValues<uint8_t>({8, 8, 8})))), .status = 400,
       .reason = "volume-wrong-magic"},
      {.name = "empty labels", .method = "PUT", .target = labels08, .status = 400,
       .reason = "upload-empty"},
      {.name = "an empty image", .method = "PUT", .target = image07, .status = 400,
       .reason = "upload-empty"},

      // ---- The pair of files of a posture, and checksums -------------------------------------
      {.name = "labels on another grid than the stored image", .method = "PUT",
       .target = labels00, .body_file = PhantomFile("p01_labels.nii.gz"), .status = 400,
       .reason = "image-grid-mismatch"},
      {.name = "an image on another grid than the stored labels", .method = "PUT",
       .target = image00, .body_file = PhantomFile("p01_image.nii.gz"), .status = 400,
       .reason = "image-grid-mismatch"},
      // reason from api/routes/route_helpers.cc (CheckedUpload)
      {.name = "a wrong ?sha256=", .method = "PUT",
       .target = labels08 + "?sha256=" + std::string(64, '0'), .body_file = p00_labels,
       .status = 400, .reason = "upload-checksum-mismatch"},
      {.name = "a wrong X-Content-SHA256", .method = "PUT", .target = labels08,
       .headers = {{"X-Content-SHA256", std::string(64, 'f')}}, .body_file = p00_labels,
       .status = 400, .reason = "upload-checksum-mismatch"},

      // ---- The web form's multipart upload (reasons from api/multipart.cc) -------------------
      // All or nothing: the valid labels are not kept when the image is refused.
      {.name = "multipart: good labels, broken image", .method = "POST", .target = form,
       .headers = {{"Content-Type", multipart}},
       .body = FormPart("posture", "", "p09") +
               FormPart("labels", "p09_labels.nii.gz", p00_labels_bytes) +
               FormPart("image", "p09_image.nii", garbage) + FormEnd(),
       .status = 400, .reason = "volume-wrong-magic", .gone = {form + "/p09"}},
      {.name = "multipart: a broken part after a file part", .method = "POST", .target = form,
       .headers = {{"Content-Type", multipart}},
       .body = FormPart("posture", "", "p09") +
               FormPart("labels", "p09_labels.nii.gz", p00_labels_bytes) + "--" + kBoundary +
               "\r\nContent-Disposition: form-data; name=\"image\"; filename=\"i.nii\"\r\n\r\n" +
               garbage,
       .status = 400, .reason = "multipart-invalid", .gone = {form + "/p09"}},
      {.name = "multipart: no boundary", .method = "POST", .target = form,
       .headers = {{"Content-Type", "multipart/form-data"}},
       .body = FormPart("posture", "", "p09") + FormEnd(), .status = 400,
       .reason = "multipart-invalid"},
      {.name = "multipart: a boundary of 71 characters", .method = "POST", .target = form,
       .headers = {{"Content-Type", "multipart/form-data; boundary=" + std::string(71, 'b')}},
       .body = "--" + std::string(71, 'b') + "--\r\n", .status = 400,
       .reason = "multipart-invalid"},
      {.name = "multipart: not multipart at all", .method = "POST", .target = form,
       .headers = {{"Content-Type", "text/plain"}}, .body = "p09", .status = 400,
       .reason = "multipart-invalid"},
      {.name = "multipart: no posture field", .method = "POST", .target = form,
       .headers = {{"Content-Type", multipart}},
       .body = FormPart("labels", "p09_labels.nii.gz", p00_labels_bytes) + FormEnd(),
       .status = 400, .reason = "multipart-invalid", .gone = {form + "/p09"}},
      {.name = "multipart: no file", .method = "POST", .target = form,
       .headers = {{"Content-Type", multipart}},
       .body = FormPart("posture", "", "p09") + FormEnd(), .status = 400,
       .reason = "multipart-invalid"},
      {.name = "multipart: a part without a name", .method = "POST", .target = form,
       .headers = {{"Content-Type", multipart}},
       .body = "--" + kBoundary + "\r\nContent-Disposition: form-data\r\n\r\np09\r\n" + FormEnd(),
       .status = 400, .reason = "multipart-invalid"},
      {.name = "multipart: posture 0xFF", .method = "POST", .target = form,
       .headers = {{"Content-Type", multipart}},
       .body = FormPart("posture", "", "\xff") +
               FormPart("labels", "labels.nii.gz", p00_labels_bytes) + FormEnd(),
       .status = 400, .reason = "posture-name-invalid"},
      {.name = "multipart: posture ..", .method = "POST", .target = form,
       .headers = {{"Content-Type", multipart}},
       .body = FormPart("posture", "", "..") +
               FormPart("labels", "labels.nii.gz", p00_labels_bytes) + FormEnd(),
       .status = 400, .reason = "posture-name-invalid"},

      // ---- Motion capture (reasons from core/mocap/marker_trajectories.cc, segment_poses.cc,
      //      api/routes/mocap_routes.cc MocapOptions, server/service/sqlite_backend.cc PutMocap) ---------
      {.name = "mocap: an empty file", .method = "PUT", .target = mocap, .status = 400,
       .reason = "upload-empty"},
      {.name = "mocap: a TRC with a bad header", .method = "PUT", .target = mocap,
       .body = "PathFileType\t4\t(X/Y/Z)\tjunk.trc\nnonsense\n", .status = 400,
       .reason = "mocap-invalid"},
      {.name = "mocap: a TRC whose NumMarkers is wrong", .method = "PUT", .target = mocap,
       .body = [] {
         std::string t = kTrc;
         t.replace(t.find("\t3\t3\tmm"), 7, "\t3\t9\tmm");
         return t;
       }(),
       .status = 400, .reason = "mocap-invalid"},
      {.name = "mocap: a CSV with non-numeric values", .method = "PUT", .target = mocap,
       .body = "Frame,Time,PP2_1_X,PP2_1_Y,PP2_1_Z\n1,0,a,b,c\n", .status = 400,
       .reason = "mocap-invalid"},
      {.name = "mocap: binary garbage", .method = "PUT", .target = mocap,
       .body = std::string("\x00\x01\xff\xfe", 4) + garbage, .status = 400,
       .reason = "mocap-invalid"},
      {.name = "mocap: frames=%ff", .method = "PUT", .target = mocap + "?frames=%ff", .body = kTrc,
       .status = 400, .reason = "query-invalid"},
      {.name = "mocap: markers=PP2=%ff,b,c", .method = "PUT",
       .target = mocap + "?markers=PP2=%ff,b,c", .body = kTrc, .status = 400,
       .reason = "markers-missing"},  // a name no recording has; echoed as valid UTF-8
      {.name = "mocap: markers of an unknown segment", .method = "PUT",
       .target = mocap + "?markers=XX9=a,b,c", .body = kTrc, .status = 400,
       .reason = "markers-invalid"},
      {.name = "mocap: reference_frame=1e300", .method = "PUT",
       .target = mocap + "?reference_frame=1e300", .body = kTrc, .status = 400,
       .reason = "query-invalid"},
      {.name = "mocap: frames=1e19 (beyond int64)", .method = "PUT",
       .target = mocap + "?frames=1e19", .body = kTrc, .status = 400, .reason = "query-invalid"},
      {.name = "mocap: reference_time=nan", .method = "PUT",
       .target = mocap + "?reference_time=nan", .body = kTrc, .status = 400,
       .reason = "query-invalid"},
      {.name = "mocap: reference_frame and reference_time", .method = "PUT",
       .target = mocap + "?reference_frame=1&reference_time=0", .body = kTrc, .status = 400,
       .reason = "query-invalid"},
      {.name = "mocap: a frame the file does not have", .method = "PUT",
       .target = mocap + "?frames=2,999", .body = kTrc, .status = 400,
       .reason = "mocap-frames-invalid"},
      {.name = "mocap: none recorded yet", .method = "GET", .target = mocap, .status = 404,
       .reason = "mocap-not-found"},

      // ---- Pose review: the hand has no poses yet --------------------------------------------
      // A body that is no review is refused before the pose is looked up (core/io/
      // pose_json.cc, PoseReviewFromJson); a review finds no pose to review.
      {.name = "review: cluster -1", .method = "PUT", .target = review,
       .body = R"({"cluster": -1})", .status = 404, .reason = "pose-not-found"},
      {.name = "review: cluster 2^31", .method = "PUT", .target = review,
       .body = R"({"cluster": 2147483648})", .status = 404, .reason = "pose-not-found"},
      {.name = "review: discard as a string", .method = "PUT", .target = review,
       .body = R"({"discard": "yes"})", .status = 400, .reason = "review-invalid"},
      {.name = "review: an empty object", .method = "PUT", .target = review, .body = "{}",
       .status = 400, .reason = "review-invalid"},
      {.name = "review: an unknown bone", .method = "PUT", .target = h + "/poses/p01/XX9",
       .body = R"({"discard": true})", .status = 404, .reason = "pose-not-found"},
      {.name = "review: a JSON array", .method = "PUT", .target = review, .body = "[1]",
       .status = 400, .reason = "json-malformed"},

      // ---- Models, jobs and hands that do not exist ------------------------------------------
      {.name = "an unknown model", .method = "GET", .target = "/v1/models/nope", .status = 404,
       .reason = "model-not-found"},
      {.name = "the pose of an unknown model", .method = "POST",
       .target = "/v1/models/nope/pose", .body = R"({"coordinates": {"MCP3_flexion": 1e308}})",
       .status = 404, .reason = "model-not-found"},
      {.name = "malformed JSON for a model's pose", .method = "POST",
       .target = "/v1/models/nope/pose", .body = "{", .status = 400,
       .reason = "json-malformed"},
      {.name = "the bundle of an unknown model", .method = "GET", .target = "/v1/models/nope/osim",
       .status = 404, .reason = "model-not-found"},
      {.name = "the report of an unknown model", .method = "GET",
       .target = "/v1/models/nope/report", .status = 404, .reason = "model-not-found"},
      {.name = "the meshes of an unknown model", .method = "GET",
       .target = "/v1/models/nope/meshes", .status = 404, .reason = "model-not-found"},
      // reason from api/routes/viewer_routes.cc: names only, never a path
      {.name = "a viewer file that is not one", .method = "GET",
       .target = "/v1/viewer/nothing.js", .status = 404, .reason = "viewer-file-not-found"},
      {.name = "a viewer file named by a path", .method = "GET",
       .target = "/v1/viewer/..%2F..%2Fetc%2Fpasswd", .status = 404,
       .reason = "viewer-file-not-found"},
      // reason from api/routes/report_routes.cc (comparison)
      {.name = "a comparison without mocap=", .method = "GET",
       .target = "/v1/models/nope/comparison", .status = 400, .reason = "query-invalid"},
      {.name = "a comparison as XML", .method = "GET",
       .target = "/v1/models/nope/comparison?mocap=x&format=xml", .status = 400,
       .reason = "query-invalid"},
      {.name = "an unknown job", .method = "GET", .target = "/v1/jobs/nope", .status = 404,
       .reason = "job-not-found"},
      {.name = "cancelling an unknown job", .method = "DELETE", .target = "/v1/jobs/nope",
       .status = 404, .reason = "job-not-found"},
      {.name = "deleting an unknown hand", .method = "DELETE", .target = "/v1/hands/nope",
       .status = 404, .reason = "hand-not-found"},
      {.name = "a posture of an unknown hand", .method = "GET",
       .target = "/v1/hands/nope/postures/p00", .status = 404, .reason = "hand-not-found"},
      // reason from server/service/sqlite_backend.cc (GetPosture)
      {.name = "an unknown posture", .method = "GET", .target = form + "/p42", .status = 404,
       .reason = "posture-not-found"},
  };
  // clang-format on
}

// Requests that must succeed, next to the refused ones: the checks are not too eager.
std::vector<Row> BadInputTable::GoodRows() const {
  const std::string h = H();
  // clang-format off
  return {
      // RFC 7235: the scheme is case-insensitive.
      {.name = "lowercase bearer", .method = "GET", .target = h,
       .headers = {{"Authorization", "bearer " + alice_}}, .status = 200, .as = As::kNobody},
      {.name = "uppercase BEARER", .method = "GET", .target = "/v1/hands",
       .headers = {{"Authorization", "BEARER " + alice_}}, .status = 200, .as = As::kNobody},
      {.name = "the reference posture", .method = "GET", .target = h + "/postures/p00",
       .status = 200},
      {.name = "the health check without a token", .method = "GET", .target = "/healthz",
       .status = 200, .as = As::kNobody},
      {.name = "the API description", .method = "GET", .target = "/openapi.json", .status = 200,
       .as = As::kNobody},
      {.name = "the largest page of hands", .method = "GET", .target = "/v1/hands?page_size=500",
       .status = 200},
      {.name = "the largest page of postures", .method = "GET",
       .target = h + "/postures?page_size=1000", .status = 200},
      {.name = "a first page by token", .method = "GET",
       .target = "/v1/hands?page_size=1&page_token=0", .status = 200},
  };
  // clang-format on
}

TEST_F(BadInputTable, EveryKindOfBadInputIsAStableProblemAndChangesNothing) {
  const std::vector<Row> bad = BadRows();
  ASSERT_GE(bad.size(), 60u);
  {
    const std::vector<std::string> left = TempLeftovers();
    ASSERT_TRUE(left.empty()) << ::testing::PrintToString(left);
  }
  const int64_t jobs_before = ReadOnlyDb(DbPath()).Int("SELECT COUNT(*) FROM jobs");
  Snapshot baseline = Take();
  ASSERT_EQ(baseline.files.size(), 2u) << "p00's labels and image";
  std::vector<std::string> failed;
  for (const Row& row : bad) {
    if (!Walk(row, baseline, failed)) {
      FAIL() << "the server had to be restarted too often; the table stopped at " << row.name;
    }
  }
  for (const Row& row : GoodRows()) {
    if (!Walk(row, baseline, failed)) FAIL() << "the server had to be restarted too often";
  }
  // None of the refused registrations became a job (that could fail, or crash a worker, later).
  const ReadOnlyDb db(DbPath());
  EXPECT_EQ(db.Int("SELECT COUNT(*) FROM jobs"), jobs_before);
  EXPECT_EQ(db.Int("SELECT COUNT(*) FROM jobs WHERE kind = 'registration'"), 0);
  EXPECT_EQ(db.Int("SELECT COUNT(*) FROM jobs WHERE state = 'failed' AND kind <> 'ingest'"), 0);
  if (!failed.empty()) {
    std::string names;
    for (const std::string& n : failed) names += "\n  " + n;
    std::printf("%zu of %zu rows failed:%s\n", failed.size(), bad.size() + GoodRows().size(),
                names.c_str());
  }
}

// ---- Integrity --------------------------------------------------------------------------------

// A posture's label map and image are checked against each other when the second arrives; two
// uploads racing may not both pass the check against a posture that had neither.
TEST_F(BadInput, ConcurrentImageAndLabelsOnDifferentGridsStoreAConsistentPair) {
  StartServer();
  const std::string hand = CreateHand(alice_, "race");
  ASSERT_FALSE(hand.empty());
  // Two grids of the same size in bytes, so that both uploads take as long to arrive and be
  // read (8 MiB each, float32: labels holding whole numbers).
  const std::array<int, 3> a = {128, 128, 128}, b = {128, 128, 127};
  const std::string labels = Nifti1(a, kFloat32, 32, Raw(LabelValues<float>(a)));
  const std::string image = Nifti1(b, kFloat32, 32, Raw(GreyValues(b)), 1.0f);
  for (int attempt = 0; attempt < 6; ++attempt) {
    SCOPED_TRACE(fmt::format("attempt {}", attempt));
    const std::string posture = fmt::format("/v1/hands/{}/postures/race{}", hand, attempt);
    Answer put_labels, put_image;
    std::latch start(2);
    std::thread t1([&] {
      start.arrive_and_wait();
      put_labels = Upload(posture + "/labels", alice_, labels);
    });
    std::thread t2([&] {
      start.arrive_and_wait();
      put_image = Upload(posture + "/image", alice_, image);
    });
    t1.join();
    t2.join();
    EXPECT_LE((put_labels.status == 200) + (put_image.status == 200), 1)
        << "both files of different grids were stored";
    for (const Answer* r : {&put_labels, &put_image}) {
      if (r->status == 200) continue;
      EXPECT_EQ(r->status, 400) << Printable(r->body) << r->failure;
      EXPECT_EQ(ProblemType(*r), std::string(kProblemBase) + "image-grid-mismatch")
          << Printable(r->body);
    }
    const Answer got = Call("GET", posture, alice_);
    ASSERT_EQ(got.status, 200) << got.body;
    const nlohmann::json p = got.Json();
    ASSERT_TRUE(p.is_object()) << got.body;
    EXPECT_FALSE(Has(p, "labels") && Has(p, "image"))
        << "the posture holds labels and an image on different grids: " << got.body;
    EXPECT_EQ(Has(p, "labels"), put_labels.status == 200) << got.body;
    EXPECT_EQ(Has(p, "image"), put_image.status == 200) << got.body;
  }
}

// A registration asked for while one of the hand's is queued or running is that one.
TEST_F(BadInput, ASecondRegistrationAnswersWithTheRunningJob) {
  StartServer();
  const std::string hand = CreateHand(alice_, "twice");
  ASSERT_FALSE(hand.empty());
  for (const char* p : {"p00", "p01", "p02"}) {
    for (const char* kind : {"labels", "image"}) {
      const Answer a = Upload(fmt::format("/v1/hands/{}/postures/{}/{}", hand, p, kind), alice_,
                              testing::ReadFile(PhantomFile(fmt::format("{}_{}.nii.gz", p, kind))));
      ASSERT_EQ(a.status, 200) << p << " " << kind << ": " << a.body;
    }
  }
  const std::string target = "/v1/hands/" + hand + "/registrations";
  const Answer first = Call("POST", target, alice_, R"({"repeats": 100})");
  const Answer second = Call("POST", target, alice_, R"({"repeats": 100})");
  ASSERT_EQ(first.status, 202) << first.body;
  EXPECT_TRUE(second.status == 200 || second.status == 202) << second.status << " " << second.body;
  const nlohmann::json j1 = first.Json(), j2 = second.Json();
  ASSERT_TRUE(j1.is_object() && j1.contains("id")) << first.body;
  ASSERT_TRUE(j2.is_object() && j2.contains("id")) << second.body;
  EXPECT_EQ(j2["id"].dump(), j1["id"].dump());
  EXPECT_EQ(
      ReadOnlyDb(DbPath()).Int(
          "SELECT COUNT(*) FROM jobs WHERE kind = 'registration' AND hand_id = '" + hand + "'"),
      1);
  // Not needed any more: cancelled, and waited for, so that the server stops promptly.
  Call("DELETE", "/v1/jobs/" + j1["id"].get<std::string>(), alice_);
  WaitForJobs(120);
}

// Files are stored once by content and shared between hands; a deleted hand takes with it
// those that no other hand uses.
TEST_F(BadInput, DeletingAHandRemovesItsFiles) {
  StartServer();
  const std::string doomed = CreateHand(alice_, "doomed");
  const std::string kept = CreateHand(alice_, "kept");
  ASSERT_FALSE(doomed.empty());
  ASSERT_FALSE(kept.empty());
  const std::array<int, 3> d = {20, 18, 16};
  const std::string own = LabelsNii(d, 4);     // MC2: only the doomed hand's
  const std::string shared = LabelsNii(d, 7);  // PD2 (default labels): both hands
  const auto put = [&](const std::string& hand, const std::string& posture,
                       const std::string& bytes) {
    const Answer a =
        Upload("/v1/hands/" + hand + "/postures/" + posture + "/labels", alice_, bytes);
    EXPECT_EQ(a.status, 200) << a.body;
    return LabelsSha256(a.Json());
  };
  const std::string own_sha = put(doomed, "p00", own);
  const std::string shared_sha = put(doomed, "p01", shared);
  ASSERT_EQ(put(kept, "p00", shared), shared_sha);
  ASSERT_FALSE(own_sha.empty());
  ASSERT_NE(own_sha, shared_sha);
  const auto file_of = [&](const std::string& sha256) { return data_ + "/files/" + sha256; };
  ASSERT_TRUE(fs::exists(file_of(own_sha)));
  ASSERT_TRUE(fs::exists(file_of(shared_sha)));
  WaitForJobs(60);

  const Answer deleted = Call("DELETE", "/v1/hands/" + doomed, alice_);
  ASSERT_EQ(deleted.status, 204) << deleted.body;
  // Removed when the hand is (or soon after, if the store collects unreferenced files).
  for (int i = 0; i < 100 && fs::exists(file_of(own_sha)); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(fs::exists(file_of(own_sha))) << "the deleted hand's own file is still stored";
  EXPECT_TRUE(fs::exists(file_of(shared_sha))) << "a file another hand uses was removed";
  const Answer still = Call("GET", "/v1/hands/" + kept + "/postures/p00", alice_);
  ASSERT_EQ(still.status, 200) << still.body;
  EXPECT_EQ(LabelsSha256(still.Json()), shared_sha) << still.body;
  // The same bytes once more, to a new posture of the kept hand: the store still has them.
  EXPECT_EQ(put(kept, "p01", shared), shared_sha);
}

// A label map that also holds another structure (a carpal, value 25): refused unless the
// upload says other=background; then stored, the bone read, the other value and its voxels
// shown on the posture - and the choice kept with it for every later read.
TEST_F(BadInput, OtherStructuresAreReadAsBackgroundWhenTheUploadSaysSo) {
  StartServer();
  const std::string hand = CreateHand(alice_, "with a carpal");
  ASSERT_FALSE(hand.empty());
  const std::array<int, 3> d = {20, 18, 16};
  std::vector<uint8_t> values = LabelValues<uint8_t>(d, 4);            // MC2, 125 voxels
  for (size_t i = 0; i < 10; ++i) values[values.size() - 1 - i] = 25;  // a carpal, 10 voxels
  const std::string bytes = Nifti1(d, kUInt8, 8, Raw(values));
  const std::string target = "/v1/hands/" + hand + "/postures/p00/labels";
  const Answer strict = Upload(target, alice_, bytes);
  EXPECT_EQ(strict.status, 400) << strict.body;
  EXPECT_EQ(strict.Json().value("reason", ""), "labels-unknown") << strict.body;
  EXPECT_EQ(Call("GET", "/v1/hands/" + hand + "/postures/p00", alice_).status, 404)
      << "a refused upload stores nothing";

  const Answer allowed = Upload(target + "?other=background", alice_, bytes);
  ASSERT_EQ(allowed.status, 200) << allowed.body;
  const nlohmann::json posture = allowed.Json();
  EXPECT_EQ(posture["label_mapping"], "other=background") << posture.dump();
  EXPECT_EQ(posture["ingest"]["bones"]["MC2"], 125) << posture.dump();
  ASSERT_EQ(posture["ingest"]["other_labels"].size(), 1u) << posture.dump();
  EXPECT_EQ(posture["ingest"]["other_labels"][0]["value"], 25);
  EXPECT_EQ(posture["ingest"]["other_labels"][0]["voxels"], 10);
  // The ingest job reads the stored map again, with the same choice: it succeeds.
  WaitForJobs(60);
  const nlohmann::json jobs = Call("GET", "/v1/hands/" + hand + "/postures/p00", alice_).Json();
  EXPECT_TRUE(jobs["ingest"].contains("points")) << jobs.dump();

  // With a mapping too, and through the web form's field.
  const Answer mapped = Upload(target + "?labels=MC2:4&other=background", alice_, bytes);
  ASSERT_EQ(mapped.status, 200) << mapped.body;
  EXPECT_EQ(mapped.Json()["label_mapping"], "MC2:4;other=background");
}

// A lab's own label values, named in its ITK-SNAP label description file, uploaded once per
// hand: every later upload without labels= reads with it, the postures already stored are
// read again with it, and a table that a stored map cannot be read with changes nothing.
TEST_F(BadInput, AHandsLabelTableNamesTheBonesOfEveryUpload) {
  StartServer();
  const std::string hand = CreateHand(alice_, "lab labels");
  ASSERT_FALSE(hand.empty());
  const std::string h = "/v1/hands/" + hand;
  const std::array<int, 3> d = {20, 18, 16};
  std::vector<uint8_t> values = LabelValues<uint8_t>(d, 104);          // the lab's MC2
  for (size_t i = 0; i < 10; ++i) values[values.size() - 1 - i] = 25;  // its scaphoid
  const std::string lab_map = Nifti1(d, kUInt8, 8, Raw(values));
  EXPECT_EQ(Upload(h + "/postures/p00/labels", alice_, lab_map).status, 400);
  // p01 was uploaded before the table, with a mapping of its own.
  ASSERT_EQ(
      Upload(h + "/postures/p01/labels?labels=MC2:104&other=background", alice_, lab_map).status,
      200);

  const std::string table =
      "# ITK-SnAP Label Description File\n"
      "    0     0    0    0        0  0  0    \"Clear Label\"\n"
      "  104   255  255    0        1  1  1    \"Left index metacarpal\"\n"
      "  105     0  255  255        1  1  1    \"Left index proximal phalanx\"\n"
      "   25   205  133   63        1  1  1    \"Scaphoid\"\n";
  const Answer put = Upload(h + "/label-table", alice_, table);
  ASSERT_EQ(put.status, 200) << put.body;
  const nlohmann::json answer = put.Json();
  EXPECT_EQ(answer["label_mapping"], "MC2:104,PP2:105;other=25") << put.body;
  ASSERT_EQ(answer["label_table"]["bones"].size(), 2u) << put.body;
  EXPECT_EQ(answer["label_table"]["bones"][0]["name"], "Left index metacarpal");
  EXPECT_EQ(answer["label_table"]["others"][0]["name"], "Scaphoid");
  EXPECT_EQ(answer["reingested_postures"], 0) << "p01 has a mapping of its own";
  const nlohmann::json shown = Call("GET", h, alice_).Json();
  EXPECT_EQ(shown["label_mapping"], answer["label_mapping"]);
  EXPECT_EQ(shown["label_table"], answer["label_table"]);

  // An upload that says nothing reads with the hand's table.
  const Answer p00 = Upload(h + "/postures/p00/labels", alice_, lab_map);
  ASSERT_EQ(p00.status, 200) << p00.body;
  EXPECT_EQ(p00.Json()["label_mapping"], answer["label_mapping"]);
  EXPECT_EQ(p00.Json()["ingest"]["bones"]["MC2"], 125);
  // The posture uploaded with a mapping of its own keeps it.
  const nlohmann::json p01 = Call("GET", h + "/postures/p01", alice_).Json();
  EXPECT_EQ(p01["label_mapping"], "MC2:104;other=background") << p01.dump();
  // other= alone keeps the hand's mapping: the lab's values are still its bones.
  const Answer other_only = Upload(h + "/postures/p02/labels?other=background", alice_, lab_map);
  ASSERT_EQ(other_only.status, 200) << other_only.body;
  EXPECT_EQ(other_only.Json()["label_mapping"], "MC2:104,PP2:105;other=background");
  EXPECT_EQ(other_only.Json()["ingest"]["bones"]["MC2"], 125);
  // A value the table does not name is no other structure: refused (it may be a bone the
  // table forgot).
  std::vector<uint8_t> unnamed = values;
  unnamed[0] = 30;
  const Answer forgot =
      Upload(h + "/postures/p03/labels", alice_, Nifti1(d, kUInt8, 8, Raw(unnamed)));
  EXPECT_EQ(forgot.status, 400) << forgot.body;
  EXPECT_EQ(forgot.Json().value("reason", ""), "labels-unknown") << forgot.body;

  // A new table re-reads the postures that follow the hand's (p00, p02 took the hand's
  // mapping; p02 with its own other= choice does not follow it any more).
  const std::string renamed = table + "   26   1 1 1        1  1  1    \"Lunate\"\n";
  const Answer again = Upload(h + "/label-table", alice_, renamed);
  ASSERT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(again.Json()["reingested_postures"], 1) << again.body;
  EXPECT_EQ(Call("GET", h + "/postures/p00", alice_).Json()["label_mapping"],
            "MC2:104,PP2:105;other=25,26");
  const nlohmann::json answer2 = again.Json();

  // Ambiguous tables and text that is no table are refused; what was set stays.
  for (const auto& [bad, reason] : std::vector<std::pair<std::string, std::string>>{
           {"1 Metacarpal\n", "label-table-ambiguous"},
           {"1 PP2\n2 index_proximal_phalanx\n", "label-table-ambiguous"},
           {"1 Skin\n", "label-table-no-bones"},
           {"not a table\n", "label-table-invalid"},
           {std::string((1 << 20) + 1, '#'), "label-table-invalid"},
           // The stored maps hold 104 and 25, which this table does not name as bones.
           {"7 PD2\n", "label-table-conflict"}}) {
    const Answer a = Upload(h + "/label-table", alice_, bad);
    EXPECT_EQ(a.Json().value("reason", ""), reason) << bad.substr(0, 40) << ": " << a.body;
  }
  EXPECT_EQ(Call("GET", h, alice_).Json()["label_mapping"], answer2["label_mapping"]);
  // Another user's hand reads as missing.
  EXPECT_EQ(Upload(h + "/label-table", bob_, table).status, 404);

  // Back to the default: the stored maps (104, 25) cannot be read strictly - refused.
  const Answer back = Call("DELETE", h + "/label-table", alice_);
  EXPECT_EQ(back.status, 409) << back.body;
  EXPECT_EQ(back.Json().value("reason", ""), "label-table-conflict");
  WaitForJobs(60);
}

// A hand created with a label mapping (no table: the lab types its values once) reads every
// upload that names none with it; a new mapping reads the postures that follow it again; one
// that a stored map cannot be read with, or that is no mapping, changes nothing.
TEST_F(BadInput, AHandsLabelMappingNamesTheBonesOfEveryUpload) {
  StartServer();
  const auto create = [&](const nlohmann::json& body) {
    return Call("POST", "/v1/hands", alice_, body.dump());
  };
  for (const nlohmann::json& bad :
       {nlohmann::json{{"name", "x"}, {"label_mapping", "MC2:0"}},
        nlohmann::json{{"name", "x"}, {"label_mapping", "MC2:4,MC2:5"}},
        nlohmann::json{{"name", "x"}, {"label_mapping", 7}},
        nlohmann::json{{"name", "x"}, {"label_mapping", std::string(70000, 'M')}}}) {
    const Answer a = create(bad);
    EXPECT_EQ(a.status, 400) << bad.dump().substr(0, 80);
    EXPECT_EQ(a.Json().value("reason", ""), "labels-mapping-invalid") << a.body;
  }
  const Answer made = create({{"name", "typed"}, {"label_mapping", "MC2:104;other=background"}});
  ASSERT_EQ(made.status, 201) << made.body;
  EXPECT_EQ(made.Json()["label_mapping"], "MC2:104;other=background");
  const std::string h = "/v1/hands/" + made.Json()["id"].get<std::string>();

  const std::array<int, 3> d = {20, 18, 16};
  std::vector<uint8_t> values = LabelValues<uint8_t>(d, 104);          // the lab's MC2
  for (size_t i = 0; i < 10; ++i) values[values.size() - 1 - i] = 25;  // and PP2, or a carpal
  const std::string lab_map = Nifti1(d, kUInt8, 8, Raw(values));
  const Answer p00 = Upload(h + "/postures/p00/labels", alice_, lab_map);
  ASSERT_EQ(p00.status, 200) << p00.body;
  EXPECT_EQ(p00.Json()["label_mapping"], "MC2:104;other=background");
  EXPECT_EQ(p00.Json()["ingest"]["bones"]["MC2"], 125);
  // The upload's answer names the ingest it queued, for a script to poll.
  ASSERT_TRUE(p00.Json()["ingest_job"].is_string()) << p00.body;
  const std::string first_ingest = p00.Json()["ingest_job"].get<std::string>();
  const nlohmann::json job = Call("GET", "/v1/jobs/" + first_ingest, alice_).Json();
  EXPECT_EQ(job["kind"], "ingest") << job.dump();
  EXPECT_EQ(job["params"]["posture"], "p00") << job.dump();

  const auto put = [&](const std::string& body) {
    return Call("PUT", h + "/label-mapping", alice_, body);
  };
  const Answer changed = put(R"({"label_mapping": "MC2:104,PP2:25"})");
  ASSERT_EQ(changed.status, 200) << changed.body;
  EXPECT_EQ(changed.Json()["label_mapping"], "MC2:104,PP2:25");
  EXPECT_TRUE(changed.Json()["label_table"].is_null());
  EXPECT_EQ(changed.Json()["reingested_postures"], 1);
  const nlohmann::json read = Call("GET", h + "/postures/p00", alice_).Json();
  EXPECT_EQ(read["label_mapping"], "MC2:104,PP2:25") << read.dump();
  EXPECT_EQ(read["ingest"]["bones"]["PP2"], 10) << read.dump();
  EXPECT_EQ(Call("GET", h, alice_).Json()["label_mapping"], "MC2:104,PP2:25");
  EXPECT_TRUE(read["labels_follow_hand"]) << read.dump();
  // The mapping's change queued another ingest, which the posture now names (or the first
  // one, had it still been queued).
  ASSERT_TRUE(read["ingest_job"].is_string()) << read.dump();
  EXPECT_EQ(Call("GET", "/v1/jobs/" + read["ingest_job"].get<std::string>(), alice_)
                .Json()["params"]["posture"],
            "p00");

  // p01 names its labels itself - the same as the hand's: a change of the hand's leaves it.
  const Answer own = Upload(h + "/postures/p01/labels?labels=MC2:104,PP2:25", alice_, lab_map);
  ASSERT_EQ(own.status, 200) << own.body;
  EXPECT_FALSE(own.Json()["labels_follow_hand"]) << own.body;
  const Answer swapped = put(R"({"label_mapping": "MC2:25,PP2:104"})");
  ASSERT_EQ(swapped.status, 200) << swapped.body;
  EXPECT_EQ(swapped.Json()["reingested_postures"], 1) << "p00 only";
  EXPECT_EQ(Call("GET", h + "/postures/p01", alice_).Json()["label_mapping"], "MC2:104,PP2:25");
  EXPECT_EQ(Call("GET", h + "/postures/p00", alice_).Json()["label_mapping"], "MC2:25,PP2:104");
  ASSERT_EQ(put(R"({"label_mapping": "MC2:104,PP2:25"})").status, 200);

  for (const auto& [bad, reason] : std::vector<std::pair<std::string, std::string>>{
           {R"({"label_mapping": ""})", "labels-mapping-invalid"},  // null resets, not ""
           {R"({"label_mapping": " ; "})", "labels-mapping-invalid"},
           {R"({"label_mapping": "MC2:70000"})", "labels-mapping-invalid"},
           {R"({"label_mapping": "MC2:104;other=104"})", "labels-mapping-invalid"},
           {R"({"label_mapping": "MC3:104"})", "label-table-conflict"},  // 25 unnamed
           {R"({"label_mapping": null})", "label-table-conflict"},       // 104 is no default
           {R"({"label_mapping": "MC2:104,MC2:105"})", "labels-mapping-invalid"},
           {R"({"label_mapping": ["MC2:104"]})", "labels-mapping-invalid"},
           {R"({})", "labels-mapping-invalid"},
           {R"([])", "json-malformed"}}) {
    const Answer a = put(bad);
    EXPECT_EQ(a.Json().value("reason", ""), reason) << bad << ": " << a.body;
  }
  EXPECT_EQ(Call("GET", h, alice_).Json()["label_mapping"], "MC2:104,PP2:25") << "unchanged";
  EXPECT_EQ(Call("PUT", h + "/label-mapping", bob_, R"({"label_mapping": null})").status, 404);
  WaitForJobs(60);
  EXPECT_TRUE(Call("GET", h + "/postures/p00", alice_).Json()["ingest"].contains("points"));
}

// A label map too large to read whole in a request is checked by its header when the hand's
// labels change, as at upload: the change is taken, and the ingest that reads the map with
// the new labels is where a map that cannot be read with them fails.
TEST_F(BadInput, ALargeLabelMapIsReadWithNewLabelsByItsIngest) {
  StartServer("--full-validation-limit-mb 0.001");  // 1 KiB: every map here is larger
  const Answer made = Call("POST", "/v1/hands", alice_,
                           R"({"name": "large", "label_mapping": "MC2:104;other=background"})");
  ASSERT_EQ(made.status, 201) << made.body;
  const std::string h = "/v1/hands/" + made.Json()["id"].get<std::string>();
  const std::array<int, 3> d = {20, 18, 16};
  std::vector<uint8_t> values = LabelValues<uint8_t>(d, 104);
  for (size_t i = 0; i < 10; ++i) values[values.size() - 1 - i] = 25;
  ASSERT_EQ(Upload(h + "/postures/p00/labels", alice_, Nifti1(d, kUInt8, 8, Raw(values))).status,
            200);
  ASSERT_TRUE(WaitForJobs(60));
  const Answer strict =
      Call("PUT", h + "/label-mapping", alice_, R"({"label_mapping": "MC2:104,PP2:105"})");
  ASSERT_EQ(strict.status, 200) << strict.body;
  EXPECT_EQ(strict.Json()["reingested_postures"], 1);
  const nlohmann::json p00 = Call("GET", h + "/postures/p00", alice_).Json();
  EXPECT_EQ(p00["ingest"]["validated"], "header") << p00.dump();
  ASSERT_TRUE(WaitForJobs(60));
  const ReadOnlyDb db(DbPath());
  EXPECT_EQ(db.Int("SELECT COUNT(*) FROM jobs WHERE kind = 'ingest' AND state = 'failed' AND "
                   "error LIKE '%labels-unknown%'"),
            1)
      << "value 25 is no bone and no other structure of the new mapping";
  // The job's problem names the posture's file by what it is, not where the server keeps it.
  EXPECT_EQ(db.Int("SELECT COUNT(*) FROM jobs WHERE error LIKE '%" + data_ + "%'"), 0);
}

}  // namespace
}  // namespace handkin
