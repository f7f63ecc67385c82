#include "semmap/core/internal/byte_io.h"

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap::internal {
namespace {

TEST(ByteIoTest, WhatTheWriterPutsTheReaderGets) {
  ByteWriter w;
  w.put(std::uint32_t{0xdeadbeef});
  w.put(-2.5f);
  w.putString<std::uint16_t>("mug");
  w.putString<std::uint32_t>("");
  ByteReader r(w.bytes(), "test");
  std::uint32_t u = 0;
  float f = 0;
  std::string a, b;
  ASSERT_OK(r.get(u, "u"));
  ASSERT_OK(r.get(f, "f"));
  ASSERT_OK(r.getString<std::uint16_t>(a, "a", 16));
  ASSERT_OK(r.getString<std::uint32_t>(b, "b", 16));
  EXPECT_EQ(u, 0xdeadbeefu);
  EXPECT_EQ(f, -2.5f);
  EXPECT_EQ(a, "mug");
  EXPECT_EQ(b, "");
  EXPECT_EQ(r.remaining(), 0u);
  // Little-endian on disk.
  EXPECT_EQ(static_cast<unsigned char>(w.bytes()[0]), 0xefu);
}

TEST(ByteIoTest, TruncatedAndOversizedReadsAreDataLossNamingWhatAndWhere) {
  ByteWriter w;
  w.putString<std::uint32_t>("a long class name");
  std::string s;
  ByteReader small_limit(w.bytes(), "map.smap");
  Status st = small_limit.getString<std::uint32_t>(s, "class name", 4);
  EXPECT_STATUS_CODE(st, StatusCode::kDataLoss);
  EXPECT_NE(st.message().find("map.smap: class name claims 17 bytes (limit 4)"), std::string::npos)
      << st;
  ByteReader cut(std::string_view(w.bytes()).substr(0, 6), "map.smap");
  st = cut.getString<std::uint32_t>(s, "class name", 64);
  EXPECT_STATUS_CODE(st, StatusCode::kDataLoss);
  EXPECT_NE(st.message().find("ends inside class name at byte 4"), std::string::npos) << st;
  std::uint64_t v = 0;
  ByteReader empty("", "x");
  EXPECT_STATUS_CODE(empty.get(v, "count"), StatusCode::kDataLoss);
}

TEST(ByteIoTest, TheFrameHoldsMagicVersionSizePayloadAndChecksum) {
  constexpr char kMagic[8] = {'S', 'E', 'M', 'M', 'T', 'E', 'S', 'T'};
  const std::string framed = frameWithChecksum(kMagic, 7, "payload");
  ASSERT_EQ(framed.size(), kCheckedHeaderBytes + 7 + 8);
  EXPECT_EQ(framed.substr(0, 8), "SEMMTEST");
  EXPECT_EQ(loadRaw<std::uint32_t>(framed, 8), 7u);
  EXPECT_EQ(loadRaw<std::uint64_t>(framed, 12), 7u);
  EXPECT_EQ(framed.substr(kCheckedHeaderBytes, 7), "payload");
  EXPECT_EQ(loadRaw<std::uint64_t>(framed, kCheckedHeaderBytes + 7), fnv1a64("payload"));
  // FNV-1a 64's published test vectors.
  EXPECT_EQ(fnv1a64(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cull);
}

}  // namespace
}  // namespace semmap::internal
