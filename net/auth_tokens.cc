#include "net/auth_tokens.h"

#include <set>
#include <sstream>

#include "net/secrets.h"

namespace fr::net {
namespace {

bool IsNameCharacter(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
         c == '_' || c == '@' || c == '-';
}
constexpr std::size_t kMaxNameBytes = 64;

}  // namespace

StatusOr<AuthTokenTable> AuthTokenTable::FromEntries(std::vector<AuthIdentity> entries,
                                                     const std::string& source,
                                                     const std::vector<int>& lines) {
  std::set<std::string> names, tokens;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const AuthIdentity& e = entries[i];
    const std::string where = i < lines.size() ? source + ":" + std::to_string(lines[i])
                                               : source + ": entry " + std::to_string(i + 1);
    if (e.name.size() > kMaxNameBytes) {
      return InvalidArgumentError(where + ": the name is longer than " +
                                  std::to_string(kMaxNameBytes) + " characters");
    }
    for (char c : e.name) {
      if (!IsNameCharacter(c)) {
        return InvalidArgumentError(where + ": the name '" + SanitizeForLog(e.name) +
                                    "' has a character outside [A-Za-z0-9._@-]");
      }
    }
    if (e.token.size() < kMinAuthTokenBytes) {
      return InvalidArgumentError(where + ": the token has " + std::to_string(e.token.size()) +
                                  " bytes; at least " + std::to_string(kMinAuthTokenBytes) +
                                  " are required (scripts/make-auth-token.sh makes one)");
    }
    for (char c : e.token) {
      if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
        return InvalidArgumentError(where + ": the token contains whitespace");
      }
    }
    if (!e.name.empty() && !names.insert(e.name).second) {
      return InvalidArgumentError(where + ": the name '" + e.name + "' is given twice");
    }
    if (!tokens.insert(e.token).second) {
      return InvalidArgumentError(where + ": the token is the same as an earlier entry's");
    }
  }
  return AuthTokenTable(std::move(entries));
}

StatusOr<AuthTokenTable> AuthTokenTable::Parse(const std::string& text, const std::string& source) {
  std::vector<AuthIdentity> entries;
  std::vector<int> lines;
  std::istringstream in(text);
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::vector<std::string> f = TokenLineFields(line);
    if (f.empty()) continue;
    if (f.size() > 2) {
      return InvalidArgumentError(source + ":" + std::to_string(number) +
                                  ": expected '<token>' or '<name> <token>', got " +
                                  std::to_string(f.size()) + " fields");
    }
    entries.push_back(f.size() == 1 ? AuthIdentity{"", f[0]} : AuthIdentity{f[0], f[1]});
    lines.push_back(number);
  }
  if (entries.empty()) return InvalidArgumentError(source + ": no token in the file");
  return FromEntries(std::move(entries), source, lines);
}

StatusOr<AuthTokenTable> AuthTokenTable::Load(const std::string& file, const char* env_var) {
  if (!file.empty()) {
    auto text = ReadSecretFile(file);
    if (!text.ok()) return text.status();
    return Parse(*text, file);
  }
  auto token = LoadAuthToken("", env_var);
  if (!token.ok()) return token.status();
  if (token->empty()) return AuthTokenTable();
  return FromEntries({{"", *token}}, env_var);
}

const AuthIdentity* AuthTokenTable::Match(const std::string& presented) const {
  const AuthIdentity* match = nullptr;
  for (const AuthIdentity& e : entries_) {
    const bool equal = ConstantTimeEqual(presented, e.token);
    if (equal) match = &e;
  }
  return match;
}

std::string IdentityLabel(const AuthIdentity& identity) {
  return identity.shared() ? std::string("shared") : identity.name;
}

}  // namespace fr::net
