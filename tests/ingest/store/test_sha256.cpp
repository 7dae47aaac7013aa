// SHA-256 against FIPS 180-4 / NIST CAVS examples, chunking independence, and sha256sum.
#include "ingest/store/sha256.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace {

using ave::ingest::store::Sha256;
using ave::ingest::store::to_hex;

std::string hex_of(std::string_view text) {
  Sha256 h;
  h.update(text);
  return to_hex(h.finish());
}

TEST(Sha256, FipsExamples) {
  // FIPS 180-4 examples (csrc.nist.gov "SHA256.pdf") and the empty message.
  EXPECT_EQ(hex_of(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(hex_of("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(hex_of("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(hex_of("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnopqrlmnopqrsmnopqrstnopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(hex_of(std::string(1'000'000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, PaddingBoundaries) {
  // Lengths around the 55/56/64-byte padding boundaries, checked against the one-shot digest of
  // the same bytes fed one byte at a time (a different code path through update()).
  for (std::size_t n : {55u, 56u, 57u, 63u, 64u, 65u, 119u, 120u, 128u}) {
    const std::string msg(n, 'x');
    Sha256 bytewise;
    for (char c : msg) bytewise.update(std::string_view(&c, 1));
    EXPECT_EQ(to_hex(bytewise.finish()), hex_of(msg)) << n;
  }
  // 56 bytes of 'a' crosses into a second padding block; known value.
  EXPECT_EQ(hex_of(std::string(56, 'a')), "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a");
}

TEST(Sha256, ChunkingDoesNotMatter) {
  std::mt19937 rng(7);
  std::vector<std::uint8_t> data(100'000);
  for (auto& b : data) b = static_cast<std::uint8_t>(rng());
  const std::string whole = ave::ingest::store::sha256_hex(data);
  for (int trial = 0; trial < 20; ++trial) {
    Sha256 h;
    std::size_t pos = 0;
    while (pos < data.size()) {
      const std::size_t n = std::min<std::size_t>(data.size() - pos, rng() % 200);
      h.update(std::span<const std::uint8_t>(data.data() + pos, n));
      pos += n;
    }
    EXPECT_EQ(to_hex(h.finish()), whole);
  }
}

TEST(Sha256, FinishTwiceIsAnError) {
  Sha256 h;
  h.finish();
  EXPECT_THROW(h.finish(), std::logic_error);
  EXPECT_THROW(h.update("x"), std::logic_error);
}

// Built with append: GCC 12 -O3 reports a false -Wrestrict for "literal" + std::string.
std::string fmt_name(std::size_t size) {
  std::string name = "f";
  name += std::to_string(size);
  return name;
}

TEST(Sha256, MatchesSha256sum) {
  if (!ave::test::program_available("sha256sum")) GTEST_SKIP() << "sha256sum (coreutils) is not in PATH";
  ave::test::ScratchDir dir;
  std::mt19937 rng(11);
  for (std::size_t size : {0u, 1u, 1000u, 65'536u, 65'537u, 300'001u}) {
    const auto file = dir / fmt_name(size);
    {
      std::ofstream out(file, std::ios::binary);
      for (std::size_t i = 0; i < size; ++i) out.put(static_cast<char>(rng()));
    }
    const auto r = ave::test::run_process({"sha256sum", file.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(ave::ingest::store::sha256_file_hex(file), r.out.substr(0, 64)) << size;
  }
}

TEST(Sha256, HexValidation) {
  EXPECT_TRUE(ave::ingest::store::is_sha256_hex(hex_of("abc")));
  EXPECT_FALSE(ave::ingest::store::is_sha256_hex("abc"));
  EXPECT_FALSE(ave::ingest::store::is_sha256_hex(std::string(63, 'a') + "G"));
  EXPECT_FALSE(ave::ingest::store::is_sha256_hex(std::string(64, 'A')));
}

} // namespace
