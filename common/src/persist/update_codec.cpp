#include "semmap/persist/update_codec.h"

#include <zstd.h>

#include <cstring>

namespace semmap::persist {
namespace {

constexpr std::size_t kPrefixBytes = 6;
/// A frame of 1280×720 pixels has at most ~1 M voxels and ~2 M free cells:
/// far below this cap on a decoded body.
constexpr std::uint32_t kMaxBodyBytes = 512u << 20;

class Out {
 public:
  void varint(std::uint64_t v) {
    while (v >= 0x80) {
      s_.push_back(static_cast<char>((v & 0x7F) | 0x80));
      v >>= 7;
    }
    s_.push_back(static_cast<char>(v));
  }
  template <typename T>
  void raw(T v) {
    s_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  std::string& str() { return s_; }

 private:
  std::string s_;
};

class In {
 public:
  explicit In(std::string_view s) : s_(s) {}
  bool varint(std::uint64_t& v) {
    v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (at_ >= s_.size()) return false;
      const auto b = static_cast<unsigned char>(s_[at_++]);
      v |= static_cast<std::uint64_t>(b & 0x7F) << shift;
      if ((b & 0x80) == 0) return true;
    }
    return false;
  }
  template <typename T>
  bool raw(T& v) {
    if (s_.size() - at_ < sizeof(T)) return false;
    std::memcpy(&v, s_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  std::size_t remaining() const { return s_.size() - at_; }

 private:
  std::string_view s_;
  std::size_t at_ = 0;
};

std::string encodeBody(const MapFrameUpdate& u) {
  Out o;
  const std::size_t n = static_cast<std::size_t>(u.num_classes);
  o.varint(n);
  for (std::size_t c = 0; c < n; ++c) o.raw(c < u.log_offset.size() ? u.log_offset[c] : 0.0f);
  for (std::size_t c = 0; c < n; ++c)
    o.raw(c < u.log_voxel_prior.size() ? u.log_voxel_prior[c] : 0.0f);
  o.raw(u.evidence_log_floor);
  const std::size_t v = u.voxel_morton.size();
  o.varint(v);
  std::uint64_t prev = 0;
  for (const std::uint64_t m : u.voxel_morton) {
    o.varint(m - prev);  // ascending (applyUpdate checks it)
    prev = m;
  }
  for (std::size_t i = 0; i < v; ++i) o.varint(i < u.voxel_pixels.size() ? u.voxel_pixels[i] : 0);
  for (std::size_t c = 0; c < n; ++c) {
    for (std::size_t i = 0; i < v; ++i) {
      const std::size_t k = i * n + c;
      o.raw(k < u.voxel_evidence.size() ? u.voxel_evidence[k] : std::uint16_t{0});
    }
  }
  for (std::size_t a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < v; ++i) {
      const std::size_t k = i * 3 + a;
      o.raw(k < u.voxel_mean.size() ? u.voxel_mean[k] : std::uint16_t{0});
    }
  }
  o.raw(static_cast<std::uint8_t>(u.free_space));
  o.raw(u.free_level);
  o.varint(u.free_cells.size());
  const unsigned shift = 3u * u.free_level;
  prev = 0;
  for (const std::uint64_t cell : u.free_cells) {
    const std::uint64_t code = shift < 64 ? cell >> shift : 0;
    o.varint(code - prev);
    prev = code;
  }
  // Version 2: the view.
  o.raw(static_cast<std::uint8_t>(u.has_view ? 1 : 0));
  if (u.has_view) {
    for (const float f : u.sensor_origin_W) o.raw(f);
    o.raw(u.timestamp_s);
  }
  return std::move(o.str());
}

Status malformed(const std::string& what) {
  return dataLossError("journal map update: " + what);
}

Result<MapFrameUpdate> decodeBody(std::string_view body, std::uint8_t version) {
  In in(body);
  MapFrameUpdate u;
  std::uint64_t n = 0;
  if (!in.varint(n) || n > 64) return malformed("bad class count");
  u.num_classes = static_cast<int>(n);
  u.log_offset.resize(n);
  u.log_voxel_prior.resize(n);
  for (float& f : u.log_offset)
    if (!in.raw(f)) return malformed("ends inside log_offset");
  for (float& f : u.log_voxel_prior)
    if (!in.raw(f)) return malformed("ends inside log_voxel_prior");
  if (!in.raw(u.evidence_log_floor)) return malformed("ends inside evidence_log_floor");
  std::uint64_t v = 0;
  // Every voxel takes at least 1 + 1 + 2n + 6 bytes: bound V by the input.
  if (!in.varint(v) || v > in.remaining() / (8 + 2 * n)) return malformed("bad voxel count");
  u.voxel_morton.resize(v);
  u.voxel_pixels.resize(v);
  u.voxel_evidence.resize(v * n);
  u.voxel_mean.resize(v * 3);
  std::uint64_t m = 0;
  for (std::uint64_t& key : u.voxel_morton) {
    std::uint64_t d = 0;
    if (!in.varint(d)) return malformed("ends inside the voxel keys");
    m += d;
    key = m;
  }
  for (std::uint32_t& p : u.voxel_pixels) {
    std::uint64_t x = 0;
    if (!in.varint(x) || x > 0xFFFFFFFFull) return malformed("bad pixel count");
    p = static_cast<std::uint32_t>(x);
  }
  for (std::size_t c = 0; c < n; ++c) {
    for (std::size_t i = 0; i < v; ++i) {
      if (!in.raw(u.voxel_evidence[i * n + c])) return malformed("ends inside the evidence");
    }
  }
  for (std::size_t a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < v; ++i) {
      if (!in.raw(u.voxel_mean[i * 3 + a])) return malformed("ends inside the mean points");
    }
  }
  std::uint8_t mode = 0;
  if (!in.raw(mode) || mode > static_cast<std::uint8_t>(MapFrameUpdate::FreeSpace::kFullRayCast))
    return malformed("bad free-space mode");
  u.free_space = static_cast<MapFrameUpdate::FreeSpace>(mode);
  if (!in.raw(u.free_level) || u.free_level > 15) return malformed("bad free-space level");
  std::uint64_t cells = 0;
  if (!in.varint(cells) || cells > in.remaining()) return malformed("bad free-space cell count");
  u.free_cells.resize(cells);
  const unsigned shift = 3u * u.free_level;
  std::uint64_t code = 0;
  for (std::uint64_t& cell : u.free_cells) {
    std::uint64_t d = 0;
    if (!in.varint(d)) return malformed("ends inside the free-space cells");
    code += d;
    cell = code << shift;
  }
  if (version >= 2) {
    std::uint8_t has_view = 0;
    if (!in.raw(has_view) || has_view > 1) return malformed("bad view flag");
    u.has_view = has_view == 1;
    if (u.has_view) {
      for (float& f : u.sensor_origin_W)
        if (!in.raw(f)) return malformed("ends inside the sensor origin");
      if (!in.raw(u.timestamp_s)) return malformed("ends inside the timestamp");
    }
  }
  if (in.remaining() != 0) return malformed(std::to_string(in.remaining()) + " bytes left over");
  return u;
}

}  // namespace

std::string encodeUpdate(const MapFrameUpdate& update, const UpdateCodecOptions& options) {
  const std::string body = encodeBody(update);
  std::string out;
  out.push_back(static_cast<char>(kUpdateCodecVersion));
  const std::uint32_t raw_size = static_cast<std::uint32_t>(body.size());
  if (options.zstd_level > 0) {
    out.push_back(1);
    out.append(reinterpret_cast<const char*>(&raw_size), sizeof(raw_size));
    const std::size_t bound = ZSTD_compressBound(body.size());
    out.resize(kPrefixBytes + bound);
    const std::size_t n = ZSTD_compress(out.data() + kPrefixBytes, bound, body.data(), body.size(),
                                        options.zstd_level);
    if (!ZSTD_isError(n)) {
      out.resize(kPrefixBytes + n);
      return out;
    }
    out.resize(1);  // cannot happen with a bound-sized buffer; store it plain
  }
  out.push_back(0);
  out.append(reinterpret_cast<const char*>(&raw_size), sizeof(raw_size));
  out.append(body);
  return out;
}

Result<MapFrameUpdate> decodeUpdate(std::string_view bytes) {
  if (bytes.size() < kPrefixBytes) return malformed("shorter than its 6-byte prefix");
  const auto version = static_cast<std::uint8_t>(bytes[0]);
  if (version < 1 || version > kUpdateCodecVersion) {
    return invalidArgumentError("journal map update: codec version " + std::to_string(version) +
                                " is not supported (this build reads 1 to " +
                                std::to_string(kUpdateCodecVersion) + ")");
  }
  const auto compression = static_cast<std::uint8_t>(bytes[1]);
  std::uint32_t raw_size = 0;
  std::memcpy(&raw_size, bytes.data() + 2, sizeof(raw_size));
  const std::string_view rest = bytes.substr(kPrefixBytes);
  if (compression == 0) {
    if (rest.size() != raw_size) return malformed("body size does not match its prefix");
    return decodeBody(rest, version);
  }
  if (compression != 1) return malformed("unknown compression " + std::to_string(compression));
  if (raw_size > kMaxBodyBytes)
    return malformed("declared body of " + std::to_string(raw_size) + " bytes");
  const unsigned long long content = ZSTD_getFrameContentSize(rest.data(), rest.size());
  if (content == ZSTD_CONTENTSIZE_ERROR || content != raw_size)
    return malformed("zstd frame does not match its declared size");
  std::string body(raw_size, '\0');
  const std::size_t n = ZSTD_decompress(body.data(), body.size(), rest.data(), rest.size());
  if (ZSTD_isError(n) || n != raw_size)
    return malformed(std::string("zstd: ") +
                     (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "short body"));
  return decodeBody(body, version);
}

}  // namespace semmap::persist
