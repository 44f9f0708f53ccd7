// The project's fuzz targets as plain functions: one per decoder of untrusted bytes. libFuzzer
// drives them from fuzz/libfuzzer_main.cc (clang, -DFR_BUILD_FUZZERS=ON); the GoogleTest
// tests/fuzz/fuzz_corpus_test.cc replays every seed corpus in fuzz/corpus/<target>/ through
// them in every build (with ASan + UBSan in the sanitizer build).
//
// A target returns normally for any input: a rejected input is fine, a crash, a sanitizer
// report, a hang or a broken invariant (checked with FR_FUZZ_CHECK, which aborts) is a bug.
// Each returns whether the input was accepted (parsed, decoded, admitted), so that the corpus
// test can insist that every target's corpus reaches its accepting paths.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace fr::fuzz {

using Target = bool (*)(const std::uint8_t* data, std::size_t size);

// Stream parser: every message parsed re-encodes to exactly the bytes it came from.
bool MessageParser(const std::uint8_t* data, std::size_t size);
// Codec payloads: the first 4 bytes are the chunk's declared point count, the rest the payload.
bool RawDecode(const std::uint8_t* data, std::size_t size);
bool DracoDecode(const std::uint8_t* data, std::size_t size);
// The octree codec's framing only: PCL's decoder trusts its input (see codecs.h), which is
// why the client decodes octree payloads from trusted servers only.
bool OctreeFraming(const std::uint8_t* data, std::size_t size);
// The client's FrameAssembler fed a chunk sequence decoded from the input; its bounds and
// ordering guarantees are checked after every step.
bool Assembler(const std::uint8_t* data, std::size_t size);
// The client's decode path end to end: the input is a server's byte stream, parsed into
// messages whose chunks go through the assembler, the decoders and the block map, within bounds
// (a decompression bomb is a finding under libFuzzer's -rss_limit_mb).
bool ClientDecode(const std::uint8_t* data, std::size_t size);
// The server's handshake and control rules (Admit, ValidateJoin, InterpretControl) on the
// messages the input parses into, without sockets.
bool Handshake(const std::uint8_t* data, std::size_t size);
// File readers, on the input written to a scratch file.
bool PlyReader(const std::uint8_t* data, std::size_t size);
bool KlgReader(const std::uint8_t* data, std::size_t size);
// The Open3D / Redwood folder's metadata: the input as a Redwood .log trajectory and as an
// Open3D intrinsic JSON; every pose accepted is rigid, every intrinsic valid.
bool Open3dMetadata(const std::uint8_t* data, std::size_t size);

struct NamedTarget {
  const char* name;  // also the corpus directory under fuzz/corpus/
  Target fn;
};
const std::vector<NamedTarget>& Targets();

}  // namespace fr::fuzz
