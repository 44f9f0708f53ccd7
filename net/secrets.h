// Secrets on the wire: random session secrets, constant-time comparison, and the shared auth
// token, which comes from a file or an environment variable — never from argv, where `ps` shows
// it to every user of the machine.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"

namespace fr::net {

// Cryptographically random bytes (OpenSSL's RAND_bytes).
StatusOr<std::vector<std::uint8_t>> RandomBytes(std::size_t n);
// Equal contents, in time independent of where they differ (and of their lengths: both sides
// are hashed first).
bool ConstantTimeEqual(const std::string& a, const std::string& b);
bool ConstantTimeEqual(const std::uint8_t* a, const std::uint8_t* b, std::size_t n);

// The token from `file` (the token field of its first entry in the format of
// net/auth_tokens.h; the file must not be readable by group or others), else from the environment
// variable `env_var`, else empty. A file that is given but unusable is an error naming it.
StatusOr<std::string> LoadAuthToken(const std::string& file, const char* env_var);
// The contents of a secret file, refused (naming it) when missing, unreadable or readable by
// group or others.
StatusOr<std::string> ReadSecretFile(const std::string& file);
// The whitespace-separated fields of one line of a token file; none for a blank line or a
// '#' comment.
std::vector<std::string> TokenLineFields(const std::string& line);
inline constexpr const char* kAuthTokenEnv = "FR_AUTH_TOKEN";
// A server refuses shorter tokens (16 random bytes: 128 bits, beyond guessing online).
inline constexpr std::size_t kMinAuthTokenBytes = 16;

// `s` made safe for a one-line log: printable ASCII kept, everything else as \xNN, cut at
// `max_bytes` with "..." (wire strings are attacker-controlled).
std::string SanitizeForLog(const std::string& s, std::size_t max_bytes = 64);

}  // namespace fr::net
