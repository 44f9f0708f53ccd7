#include "net/secrets.h"

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <openssl/crypto.h>
#include <openssl/rand.h>
#include <openssl/sha.h>
#include <sys/stat.h>

namespace fr::net {

StatusOr<std::vector<std::uint8_t>> RandomBytes(std::size_t n) {
  std::vector<std::uint8_t> out(n);
  if (n > 0 && RAND_bytes(out.data(), static_cast<int>(n)) != 1) {
    return InternalError("RAND_bytes failed: no entropy for a session secret");
  }
  return out;
}

bool ConstantTimeEqual(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
  return CRYPTO_memcmp(a, b, n) == 0;
}

bool ConstantTimeEqual(const std::string& a, const std::string& b) {
  std::uint8_t ha[SHA256_DIGEST_LENGTH], hb[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(a.data()), a.size(), ha);
  SHA256(reinterpret_cast<const unsigned char*>(b.data()), b.size(), hb);
  return CRYPTO_memcmp(ha, hb, SHA256_DIGEST_LENGTH) == 0;
}

StatusOr<std::string> ReadSecretFile(const std::string& file) {
  struct stat st;
  if (stat(file.c_str(), &st) != 0) return NotFoundError(file + ": auth token file not found");
  if ((st.st_mode & 077) != 0) {
    return InvalidArgumentError(file +
                                ": auth token file is readable by group or others (chmod 600 it)");
  }
  std::ifstream in(file);
  std::ostringstream text;
  if (!in || !(text << in.rdbuf())) return IoError(file + ": cannot read the auth token file");
  return text.str();
}

std::vector<std::string> TokenLineFields(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> fields;
  for (std::string w; in >> w;) fields.push_back(w);
  if (!fields.empty() && fields[0][0] == '#') fields.clear();
  return fields;
}

StatusOr<std::string> LoadAuthToken(const std::string& file, const char* env_var) {
  if (!file.empty()) {
    auto text = ReadSecretFile(file);
    if (!text.ok()) return text.status();
    // The first entry: a user may be handed their line of the server's file as it is.
    std::istringstream lines(*text);
    for (std::string line; std::getline(lines, line);) {
      const std::vector<std::string> f = TokenLineFields(line);
      if (f.empty()) continue;
      if (f.size() > 2) {
        return InvalidArgumentError(file +
                                    ": expected '<token>' or '<name> <token>' as its first entry");
      }
      return f.back();
    }
    return InvalidArgumentError(file + ": the auth token is empty");
  }
  if (env_var != nullptr) {
    if (const char* v = std::getenv(env_var); v != nullptr) return std::string(v);
  }
  return std::string();
}

std::string SanitizeForLog(const std::string& s, std::size_t max_bytes) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (out.size() >= max_bytes) {
      out += "...";
      break;
    }
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += static_cast<char>(c);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "\\x%02x", c);
      out += hex;
    }
  }
  return out;
}

}  // namespace fr::net
