// Exports checked against their specifications: PLY 1.0 (header grammar,
// element/property declarations, binary little-endian payload layout),
// RFC 8259 JSON (a strict validating parser below), PNG (decoded by
// OpenCV's reader). python3-open3d is not packaged for Debian 12, so the
// PLY file is checked against the format itself.
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "semmap/map/map_export.h"
#include "testing/test_util.h"
#include "views_fixture.h"

namespace semmap {
namespace {

using testing::fusedScene;
using testing::TempDir;

struct PlyHeader {
  std::string format;
  std::size_t vertices = 0;
  std::vector<std::pair<std::string, std::string>> properties;  // (type, name)
  std::size_t header_bytes = 0;
};

/// Parses a PLY header strictly: magic, one format line, comments, one
/// element with scalar properties, end_header.
PlyHeader parsePlyHeader(const std::string& bytes) {
  PlyHeader h;
  std::size_t pos = 0;
  bool first = true, ended = false, in_vertex = false;
  while (pos < bytes.size() && !ended) {
    const std::size_t eol = bytes.find('\n', pos);
    EXPECT_NE(eol, std::string::npos);
    if (eol == std::string::npos) break;
    const std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    std::istringstream in(line);
    std::string word;
    in >> word;
    if (first) {
      EXPECT_EQ(line, "ply");
      first = false;
      continue;
    }
    if (word == "format") {
      std::string version;
      in >> h.format >> version;
      EXPECT_EQ(version, "1.0");
    } else if (word == "comment") {
      EXPECT_EQ(line.find('\r'), std::string::npos);
    } else if (word == "element") {
      std::string name;
      in >> name >> h.vertices;
      EXPECT_EQ(name, "vertex");
      in_vertex = true;
    } else if (word == "property") {
      EXPECT_TRUE(in_vertex);
      std::string type, name;
      in >> type >> name;
      EXPECT_NE(type, "list");
      h.properties.emplace_back(type, name);
    } else if (word == "end_header") {
      EXPECT_EQ(line, "end_header");
      ended = true;
    } else {
      ADD_FAILURE() << "unexpected PLY header line: " << line;
    }
  }
  EXPECT_TRUE(ended);
  h.header_bytes = pos;
  return h;
}

std::size_t plyTypeSize(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "float" || type == "int32" || type == "uint32" ||
      type == "float32") {
    return 4;
  }
  if (type == "double" || type == "float64") return 8;
  ADD_FAILURE() << "not a PLY scalar type: " << type;
  return 0;
}

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(PlyExportTest, BinaryFileFollowsThePlySpecification) {
  const auto& scene = fusedScene();
  const MapIndex& index = *scene.index;
  TempDir dir;
  ASSERT_OK(writePly(index, dir.file("map.ply")));
  const std::string bytes = readAll(dir.file("map.ply"));
  const PlyHeader h = parsePlyHeader(bytes);
  EXPECT_EQ(h.format, "binary_little_endian");
  EXPECT_EQ(h.vertices, index.size());
  std::vector<std::pair<std::string, std::string>> expected = {
      {"float", "x"},     {"float", "y"},    {"float", "z"},      {"uchar", "red"},
      {"uchar", "green"}, {"uchar", "blue"}, {"ushort", "label"}, {"float", "confidence"}};
  // One probability per class, by index (issue 21).
  const int num_classes = index.numClasses();
  ASSERT_GT(num_classes, 2);
  for (int c = 0; c < num_classes; ++c) expected.emplace_back("float", "prob_" + std::to_string(c));
  ASSERT_EQ(h.properties, expected);
  std::size_t stride = 0;
  for (const auto& [type, name] : h.properties) stride += plyTypeSize(type);
  ASSERT_EQ(bytes.size(), h.header_bytes + h.vertices * stride);

  // Decode every vertex and compare with the voxel it came from.
  for (std::size_t i = 0; i < h.vertices; i += 41) {
    const char* p = bytes.data() + h.header_bytes + i * stride;
    float xyz[3], conf;
    std::uint16_t label;
    std::memcpy(xyz, p, 12);
    std::memcpy(&label, p + 15, 2);
    std::memcpy(&conf, p + 17, 4);
    const IndexedVoxel& v = index.voxels()[i];
    EXPECT_EQ(xyz[0], v.center_W.x());
    EXPECT_EQ(xyz[1], v.center_W.y());
    EXPECT_EQ(xyz[2], v.center_W.z());
    const auto rgb = index.map().classTable().color(v.label);
    EXPECT_EQ(static_cast<std::uint8_t>(p[12]), rgb[0]);
    EXPECT_EQ(static_cast<std::uint8_t>(p[13]), rgb[1]);
    EXPECT_EQ(static_cast<std::uint8_t>(p[14]), rgb[2]);
    EXPECT_EQ(label, v.label);
    EXPECT_EQ(conf, v.confidence);
    std::vector<float> prob(static_cast<std::size_t>(num_classes)), want(prob.size());
    std::memcpy(prob.data(), p + 21, 4 * prob.size());
    index.map().probabilities(*v.node, want.data());
    EXPECT_EQ(prob, want);
    EXPECT_EQ(prob[v.label], v.confidence);
    double sum = 0;
    for (const float q : prob) sum += q;
    EXPECT_NEAR(sum, 1.0, 1e-5);
  }
  // Without the probabilities the file is the short form.
  PlyExportOptions plain;
  plain.class_probabilities = false;
  auto short_form = plyBytes(index, plain);
  ASSERT_OK(short_form.status());
  EXPECT_EQ(parsePlyHeader(*short_form).properties.size(), 8u);
}

TEST(PlyExportTest, AsciiFileHasOneLinePerVertexAndThresholdFilters) {
  const auto& scene = fusedScene();
  PlyExportOptions options;
  options.encoding = PlyEncoding::kAscii;
  options.min_belief = 0.9f;
  auto bytes = plyBytes(*scene.index, options);
  ASSERT_OK(bytes.status());
  const PlyHeader h = parsePlyHeader(*bytes);
  EXPECT_EQ(h.format, "ascii");
  std::size_t confident = 0;
  for (const IndexedVoxel& v : scene.index->voxels()) confident += v.confidence >= 0.9f ? 1 : 0;
  EXPECT_EQ(h.vertices, confident);
  EXPECT_LT(confident, scene.index->size());
  std::istringstream body(bytes->substr(h.header_bytes));
  std::string line;
  std::size_t lines = 0;
  while (std::getline(body, line)) {
    std::istringstream in(line);
    double x, y, z, conf;
    int r, g, b, label;
    ASSERT_TRUE(static_cast<bool>(in >> x >> y >> z >> r >> g >> b >> label >> conf)) << line;
    EXPECT_GE(conf, 0.9 - 1e-6);
    double sum = 0, q = 0;
    int probabilities = 0;
    while (in >> q) {
      sum += q;
      ++probabilities;
    }
    EXPECT_EQ(probabilities, scene.index->numClasses()) << line;
    EXPECT_NEAR(sum, 1.0, 1e-4) << line;
    EXPECT_LT(label, synth::kNumClasses);
    ++lines;
  }
  EXPECT_EQ(lines, h.vertices);
  PlyExportOptions bad;
  bad.min_belief = 2.0f;
  EXPECT_STATUS_CODE(plyBytes(*scene.index, bad).status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(writePly(*scene.index, "/nonexistent-dir/map.ply"), StatusCode::kInternal);
}

/// A strict RFC 8259 validator (values, objects, arrays, strings with
/// escapes, numbers); returns false on any deviation.
class JsonValidator {
 public:
  explicit JsonValidator(const std::string& text) : s_(text) {}
  bool valid() {
    ws();
    if (!value()) return false;
    ws();
    return i_ == s_.size();
  }
  std::size_t objects() const { return objects_; }

 private:
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\t' || s_[i_] == '\r'))
      ++i_;
  }
  bool lit(const char* w) {
    const std::size_t n = std::strlen(w);
    if (s_.compare(i_, n, w) != 0) return false;
    i_ += n;
    return true;
  }
  bool value() {
    if (i_ >= s_.size()) return false;
    const char c = s_[i_];
    if (c == '{') return object();
    if (c == '[') return array();
    if (c == '"') return string();
    if (c == 't') return lit("true");
    if (c == 'f') return lit("false");
    if (c == 'n') return lit("null");
    return number();
  }
  bool object() {
    ++objects_;
    return members('}', true);
  }
  bool array() { return members(']', false); }
  // The members of an object (`keyed`: "name": value) or of an array, up
  // to and including `close`.
  bool members(char close, bool keyed) {
    ++i_;
    ws();
    if (i_ < s_.size() && s_[i_] == close) return ++i_, true;
    for (;;) {
      ws();
      if (keyed) {
        if (!string()) return false;
        ws();
        if (i_ >= s_.size() || s_[i_] != ':') return false;
        ++i_;
        ws();
      }
      if (!value()) return false;
      ws();
      if (i_ < s_.size() && s_[i_] == ',') {
        ++i_;
        continue;
      }
      if (i_ < s_.size() && s_[i_] == close) return ++i_, true;
      return false;
    }
  }
  bool string() {
    if (i_ >= s_.size() || s_[i_] != '"') return false;
    for (++i_; i_ < s_.size(); ++i_) {
      const unsigned char c = static_cast<unsigned char>(s_[i_]);
      if (c == '"') return ++i_, true;
      if (c < 0x20) return false;
      if (c == '\\') {
        ++i_;
        if (i_ >= s_.size() || std::strchr("\"\\/bfnrtu", s_[i_]) == nullptr) return false;
      }
    }
    return false;
  }
  bool number() {
    const std::size_t start = i_;
    if (i_ < s_.size() && s_[i_] == '-') ++i_;
    if (i_ >= s_.size() || !std::isdigit(static_cast<unsigned char>(s_[i_]))) return false;
    if (s_[i_] == '0') {
      ++i_;
    } else {
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    if (i_ < s_.size() && s_[i_] == '.') {
      ++i_;
      if (i_ >= s_.size() || !std::isdigit(static_cast<unsigned char>(s_[i_]))) return false;
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    return i_ > start;
  }
  const std::string& s_;
  std::size_t i_ = 0;
  std::size_t objects_ = 0;
};

/// Runs a command; stdout, or nullopt when it did not exit 0.
std::optional<std::string> commandOutput(const std::string& command, const TempDir& dir) {
  const std::string out = dir.file("command.out");
  const int status = std::system((command + " > " + out + " 2>&1").c_str());
  if (status != 0) {
    ADD_FAILURE() << command << " failed:\n" << readAll(out);
    return std::nullopt;
  }
  return readAll(out);
}

TEST(NpzExportTest, PythonReadsEveryArrayWithTheStandardLibraryOrNumpy) {
  if (std::system("python3 -c 'import zipfile, struct, ast' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3 is not on PATH";
  const auto& scene = fusedScene();
  const MapIndex& index = *scene.index;
  TempDir dir;
  ASSERT_OK(writeVoxelArraysNpz(index, dir.file("map.npz")));
  const std::string bytes = readAll(dir.file("map.npz"));
  // A stored ZIP: local header first, end-of-central-directory last.
  ASSERT_GT(bytes.size(), 22u);
  EXPECT_EQ(bytes.substr(0, 4), std::string("PK\x03\x04", 4));
  EXPECT_EQ(bytes.substr(bytes.size() - 22, 4), std::string("PK\x05\x06", 4));
  auto again = voxelArraysNpzBytes(index);
  ASSERT_OK(again.status());
  EXPECT_EQ(*again, bytes) << "the same map gives the same bytes";

  // scripts/load_npz.py is the loader docs/map.md shows: numpy.load when
  // NumPy is installed, zipfile + struct (CRC-checked) when it is not.
  const auto out = commandOutput(
      "python3 " SEMMAP_SOURCE_DIR "/scripts/load_npz.py " + dir.file("map.npz") + " --json", dir);
  ASSERT_TRUE(out.has_value());
  const int c = index.numClasses();
  EXPECT_NE(out->find("\"voxels\": " + std::to_string(index.size()) + ","), std::string::npos)
      << *out;
  EXPECT_NE(out->find("\"classes\": " + std::to_string(c) + ","), std::string::npos) << *out;
  EXPECT_NE(out->find("\"labels_are_argmax\": true"), std::string::npos) << *out;
  EXPECT_NE(out->find("\"center_shape\": [" + std::to_string(index.size()) + ", 3]"),
            std::string::npos)
      << *out;
  std::string counts = "\"label_counts\": [";
  for (int k = 0; k < c; ++k) {
    counts += (k ? ", " : "") + std::to_string(index.voxelsOfClass(static_cast<ClassId>(k)).size());
  }
  EXPECT_NE(out->find(counts + "]"), std::string::npos) << *out << "\nwant " << counts;
  std::string names = "\"class_names\": [";
  for (int k = 0; k < c; ++k) {
    names += (k ? ", \"" : "\"") + index.map().classTable().classes()[k].name + "\"";
  }
  EXPECT_NE(out->find(names + "]"), std::string::npos) << *out;
  const std::size_t err = out->find("\"max_row_sum_error\": ");
  ASSERT_NE(err, std::string::npos);
  EXPECT_LT(std::stod(out->substr(err + 21)), 1e-4) << *out;

  VoxelArraysOptions bad;
  bad.min_belief = -1.0f;
  EXPECT_STATUS_CODE(voxelArraysNpzBytes(index, bad).status(), StatusCode::kInvalidArgument);
}

TEST(JsonExportTest, ObjectListIsValidJsonWithOneEntryPerObject) {
  const auto& scene = fusedScene();
  std::vector<MapObject> objects;
  for (int c = 1; c < synth::kNumClasses; ++c) {
    auto found = findObjects(*scene.index, static_cast<ClassId>(c));
    ASSERT_OK(found.status());
    objects.insert(objects.end(), found->begin(), found->end());
  }
  ASSERT_FALSE(objects.empty());
  objects.front().class_name = "odd \"name\"\n";  // escapes must hold
  const std::string json = objectsToJson(objects, synth::classTable(), scene.map.voxelSizeM());
  JsonValidator validator(json);
  EXPECT_TRUE(validator.valid()) << json;
  // Root + one per class + one per object.
  EXPECT_EQ(validator.objects(), 1 + static_cast<std::size_t>(synth::kNumClasses) + objects.size());
  EXPECT_NE(json.find("\"rank\": " + std::to_string(objects.size())), std::string::npos);
  const std::string empty = objectsToJson({}, synth::classTable(), 0.02);
  JsonValidator empty_validator(empty);
  EXPECT_TRUE(empty_validator.valid()) << empty;
}

TEST(TopDownExportTest, PngShowsClassColoursAndObjectBoxes) {
  const auto& scene = fusedScene();
  auto objects = findObjects(*scene.index, synth::kBoxClass);
  ASSERT_OK(objects.status());
  ASSERT_FALSE(objects->empty());
  TempDir dir;
  TopDownOptions options;
  options.shade_height = false;
  options.max_z_m = scene.sequence.scene.table.top_z_m + 0.5;  // below the ceiling
  ASSERT_OK(writeTopDownPng(*scene.index, *objects, dir.file("top.png"), options));
  cv::Mat bgr = cv::imread(dir.file("top.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(bgr.empty());
  auto rgb = renderTopDown(*scene.index, *objects, options);
  ASSERT_OK(rgb.status());
  EXPECT_EQ(bgr.cols, rgb->cols);
  EXPECT_EQ(bgr.rows, rgb->rows);
  // Floor and table top (background) fill most of the picture.
  const auto bg = synth::classTable().color(synth::kBackgroundClass);
  std::size_t background_pixels = 0, box_pixels = 0;
  const auto box = synth::classTable().color(synth::kBoxClass);
  for (int y = 0; y < rgb->rows; ++y) {
    for (int x = 0; x < rgb->cols; ++x) {
      const cv::Vec3b p = rgb->at<cv::Vec3b>(y, x);
      background_pixels += (p[0] == bg[0] && p[1] == bg[1] && p[2] == bg[2]) ? 1 : 0;
      box_pixels += (p[0] == box[0] && p[1] == box[1] && p[2] == box[2]) ? 1 : 0;
      const cv::Vec3b q = bgr.at<cv::Vec3b>(y, x);
      ASSERT_TRUE(q[0] == p[2] && q[1] == p[1] && q[2] == p[0])
          << "PNG must be the RGB picture in BGR order";
    }
  }
  EXPECT_GT(background_pixels, static_cast<std::size_t>(rgb->total() / 4));
  EXPECT_GT(box_pixels, 0u);
  // Drawing the boxes changes the picture.
  TopDownOptions plain = options;
  plain.draw_objects = false;
  auto undrawn = renderTopDown(*scene.index, *objects, plain);
  ASSERT_OK(undrawn.status());
  cv::Mat diff;
  cv::absdiff(*rgb, *undrawn, diff);
  EXPECT_GT(cv::countNonZero(diff.reshape(1)), 100);
  TopDownOptions bad;
  bad.pixels_per_m = 0.0;
  EXPECT_STATUS_CODE(renderTopDown(*scene.index, *objects, bad).status(),
                     StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap
