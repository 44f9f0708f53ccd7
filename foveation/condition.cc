#include "foveation/condition.h"
#include "core/visual_field.h"

#include <algorithm>
#include <cctype>
#include <sstream>

namespace fr::foveation {

int Condition::typical_region_count() const {
  switch (kind) {
    case ConditionKind::kBanded:
      return banded_region_count();
    case ConditionKind::kContinuous:
      return kContinuousTypicalRegions;
    default:
      return 1;
  }
}

void Condition::RegionRangeDeg(int region, double* lo_deg, double* hi_deg) const {
  const int last = static_cast<int>(bounds_deg.size());
  if (kind == ConditionKind::kUniform) {
    *lo_deg = kFarPeripheryInnerDeg;
    *hi_deg = kVisualFieldLimitDeg;
    return;
  }
  if (kind == ConditionKind::kReference || bounds_deg.empty()) {
    *lo_deg = 0.0;
    *hi_deg = kVisualFieldLimitDeg;
    return;
  }
  if (region < last) {
    *lo_deg = region == 0 ? 0.0 : bounds_deg[region - 1];
    *hi_deg = bounds_deg[region];
    return;
  }
  *lo_deg = std::max(kFarPeripheryInnerDeg, bounds_deg.back());
  *hi_deg = std::max(kVisualFieldLimitDeg, *lo_deg);
}

Status Condition::Validate() const {
  if ((kind == ConditionKind::kBanded || kind == ConditionKind::kContinuous) &&
      bounds_deg.empty()) {
    return InvalidArgumentError("condition '" + name + "': needs at least one eccentricity bound");
  }
  for (std::size_t i = 0; i < bounds_deg.size(); ++i) {
    const double b = bounds_deg[i];
    if (!(b > 0.0) || !(b < 90.0)) {
      return InvalidArgumentError("condition '" + name + "': bound " + std::to_string(i) + " = " +
                                  std::to_string(b) + " deg is not in (0, 90)");
    }
    if (i > 0 && !(b > bounds_deg[i - 1])) {
      return InvalidArgumentError("condition '" + name + "': bounds must increase, got " +
                                  std::to_string(bounds_deg[i - 1]) + " then " + std::to_string(b));
    }
  }
  if (bounds_deg.size() > 32) {
    return InvalidArgumentError("condition '" + name + "': at most 32 bounds");
  }
  return Status::Ok();
}

namespace {

// Every condition but `auto`: `upper` is `text` in upper case.
StatusOr<Condition> ParseBaseCondition(const std::string& text, const std::string& upper);

}  // namespace

StatusOr<Condition> ParseCondition(const std::string& text) {
  std::string upper;
  upper.reserve(text.size());
  for (char c : text) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (upper == "AUTO" || upper.rfind("AUTO:", 0) == 0) {
    // One level only: `auto:auto:...` is refused, not parsed recursively (a peer could send
    // hundreds of levels before it is authenticated).
    const std::string base_text = upper == "AUTO" ? std::string("F3") : text.substr(5);
    const std::string base_upper = upper == "AUTO" ? base_text : upper.substr(5);
    if (base_upper == "AUTO" || base_upper.rfind("AUTO:", 0) == 0) {
      return InvalidArgumentError("condition '" + text.substr(0, 64) +
                                  "': auto takes a banded base condition, not another auto");
    }
    FR_ASSIGN_OR_RETURN(Condition base, ParseBaseCondition(base_text, base_upper));
    if (base.kind != ConditionKind::kBanded || base.objects != ObjectSelection::kNone) {
      return InvalidArgumentError("condition '" + text +
                                  "': auto needs a banded base condition (F1, F2, F3 or bounds)");
    }
    base.adaptive = true;
    base.name = "auto:" + base.name;
    return base;
  }
  return ParseBaseCondition(text, upper);
}

namespace {

StatusOr<Condition> ParseBaseCondition(const std::string& text, const std::string& upper) {
  Condition c;
  c.name = upper;
  if (upper == "F0") {
    c.kind = ConditionKind::kUniform;
  } else if (upper == "F1") {
    c.bounds_deg = {kFoveaBoundDeg, kParafoveaBoundDeg, kPerifoveaBoundDeg};
  } else if (upper == "F2") {
    c.bounds_deg = {kFoveaBoundDeg, kParafoveaBoundDeg, kPerifoveaBoundDeg,
                    kNearPeripheralBoundDeg};
  } else if (upper == "F3") {
    c.bounds_deg = {kFoveaBoundDeg, kParafoveaBoundDeg, kPerifoveaBoundDeg, kNearPeripheralBoundDeg,
                    kMidPeripheralBoundDeg};
  } else if (upper == "FREF") {
    c.kind = ConditionKind::kReference;
  } else if (upper == "REF" || upper == "FOV" || upper == "SEMA" || upper == "GEOM" ||
             upper == "MERG" || upper == "SEMA_FOV" || upper == "GEOM_FOV" || upper == "MERG_FOV") {
    const bool fov = upper == "FOV" || upper.size() > 4;
    const std::string base = upper.substr(0, 4);
    c.objects = base == "SEMA"   ? ObjectSelection::kSemantic
                : base == "GEOM" ? ObjectSelection::kGeometric
                : base == "MERG" ? ObjectSelection::kMerged
                                 : ObjectSelection::kAll;
    if (fov) {
      c.bounds_deg = {kFoveaBoundDeg, kParafoveaBoundDeg, kPerifoveaBoundDeg,
                      kNearPeripheralBoundDeg, kMidPeripheralBoundDeg};  // six regions (§4.5.1.2)
    } else {
      c.kind = ConditionKind::kReference;
    }
  } else if (upper == "CONTINUOUS") {
    c.name = "continuous";
    c.kind = ConditionKind::kContinuous;
    c.bounds_deg = {kFoveaBoundDeg};
  } else {
    std::string spaced = text;
    std::replace(spaced.begin(), spaced.end(), ',', ' ');
    std::istringstream is(spaced);
    std::string token;
    while (is >> token) {
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0') {
        return InvalidArgumentError("condition '" + text +
                                    "': not F0..F3, FREF, continuous, an object condition (REF, "
                                    "SEMA, GEOM, MERG, FOV, *_FOV), auto[:BASE] or a list of "
                                    "bounds "
                                    "('" +
                                    token + "' is not a number)");
      }
      c.bounds_deg.push_back(v);
    }
    c.name = text;
  }
  FR_RETURN_IF_ERROR(c.Validate());
  return c;
}

}  // namespace

std::vector<Condition> ThesisConditions() {
  std::vector<Condition> out;
  for (const char* n : {"F0", "F1", "F2", "F3", "FREF"}) out.push_back(*ParseCondition(n));
  return out;
}

std::vector<std::string> ObjectConditionNames() {
  return {"REF", "SEMA", "GEOM", "MERG", "FOV", "SEMA_FOV", "GEOM_FOV", "MERG_FOV"};
}

}  // namespace fr::foveation
