// SourceUri: "<scheme>[:<path>][?key=value&...]" as accepted by OpenSource().
#pragma once

#include <map>
#include <string>

#include "core/status.h"
#include "remote_server/sources/source_options.h"

namespace fr {

struct SourceUri {
  std::string scheme;  // icl, tum, 7scenes, klg, openni2, synthetic
  std::string path;    // directory, file, device URI or scene name; may be empty
  std::map<std::string, std::string> query;

  // Parses `text`. Unknown schemes are rejected with the list of known ones.
  static StatusOr<SourceUri> Parse(const std::string& text);
  // Applies the query keys onto `options`; an unknown key or bad value is an error naming it.
  Status ApplyQuery(SourceOptions* options) const;
};

}  // namespace fr
