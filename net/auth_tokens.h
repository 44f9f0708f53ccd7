// The server's table of accepted tokens, one identity each. A deployment with one shared token
// (a bare token line, or FR_AUTH_TOKEN) has one anonymous identity; a deployment that gives
// each user a token names them, so that the server can cap, log and (later) resume sessions
// per user rather than per address.
//
// File format (one entry a line; blank lines and lines starting with '#' skipped):
//   <token>            a shared token: its identity has no name
//   <name> <token>     a named identity; name of [A-Za-z0-9._@-], at most 64 characters
// Tokens contain no whitespace, are at least kMinAuthTokenBytes long, and are unique; names
// are unique. The file must not be readable by group or others. A client's token file holds
// one such line (net::LoadAuthToken takes the token field of its first entry).
#pragma once

#include <string>
#include <vector>

#include "core/status.h"

namespace fr::net {

struct AuthIdentity {
  std::string name;  // empty: the shared token's anonymous identity
  std::string token;
  bool shared() const { return name.empty(); }
};

class AuthTokenTable {
 public:
  AuthTokenTable() = default;
  // Checks every rule above; an error names `source` and the entry's line (`lines[i]`, when
  // given) or its position.
  static StatusOr<AuthTokenTable> FromEntries(std::vector<AuthIdentity> entries,
                                              const std::string& source = "auth tokens",
                                              const std::vector<int>& lines = {});
  // The table of `text` (the file format above).
  static StatusOr<AuthTokenTable> Parse(const std::string& text, const std::string& source);
  // From `file` (when given; unusable or group/other-readable is an error naming it), else
  // one shared token from the environment variable `env_var`, else the empty table.
  static StatusOr<AuthTokenTable> Load(const std::string& file, const char* env_var);
  // One shared token, unchecked (StreamServerOptions::Validate checks the table it is given).
  static AuthTokenTable Shared(std::string token) {
    return AuthTokenTable({{"", std::move(token)}});
  }

  bool empty() const { return entries_.empty(); }
  std::size_t size() const { return entries_.size(); }
  const std::vector<AuthIdentity>& entries() const { return entries_; }
  // The identity whose token equals `presented`, or null. Every entry is compared in constant
  // time, whichever matches, so that the time taken says nothing about the table.
  const AuthIdentity* Match(const std::string& presented) const;

 private:
  explicit AuthTokenTable(std::vector<AuthIdentity> entries) : entries_(std::move(entries)) {}
  std::vector<AuthIdentity> entries_;
};

// The name an identity is logged and counted under ("shared" for the anonymous one).
std::string IdentityLabel(const AuthIdentity& identity);

}  // namespace fr::net
