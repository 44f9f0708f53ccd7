// Bounds-checked little-endian byte writer and reader for the wire format. The reader never
// reads past its span: every Read* returns false once the data is exhausted, and the caller
// turns that into an error naming the field.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace fr::proto {

// messages.h's kMaxStringBytes (kept here so that this header stands alone).
inline constexpr std::size_t kMaxStringBytesForReader = 4096;

class ByteWriter {
 public:
  explicit ByteWriter(std::vector<std::uint8_t>* out) : out_(out) {}
  template <typename T>
  void Put(T v) {  // integral and floating types; the project targets little-endian hosts
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    out_->insert(out_->end(), p, p + sizeof(T));
  }
  void PutString(const std::string& s);  // u16 length + bytes (truncated to kMaxStringBytes)
  void PutBytes(const std::uint8_t* data, std::size_t n) {
    out_->insert(out_->end(), data, data + n);
  }

 private:
  std::vector<std::uint8_t>* out_;
};

class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  template <typename T>
  bool Get(T* v) {
    if (size_ - pos_ < sizeof(T)) return false;
    std::memcpy(v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  // u16 length + bytes; fails when the length exceeds `max_len` or the data.
  bool GetString(std::string* s, std::size_t max_len = kMaxStringBytesForReader);
  std::size_t remaining() const { return size_ - pos_; }
  const std::uint8_t* cursor() const { return data_ + pos_; }
  void Skip(std::size_t n) { pos_ += n <= remaining() ? n : remaining(); }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

}  // namespace fr::proto
