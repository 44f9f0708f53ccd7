#include "core/validate.h"

#include <sstream>

namespace fr {
namespace {

std::string Number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

Status RequireInRange(const std::string& name, double value, double lo, double hi) {
  if (value >= lo && value <= hi) return Status::Ok();
  return InvalidArgumentError(name + " must be in [" + Number(lo) + ", " + Number(hi) + "], got " +
                              Number(value));
}

Status RequirePositive(const std::string& name, double value) {
  if (value > 0) return Status::Ok();
  return InvalidArgumentError(name + " must be > 0, got " + Number(value));
}

Status RequireNonNegative(const std::string& name, double value) {
  if (value >= 0) return Status::Ok();
  return InvalidArgumentError(name + " must be >= 0, got " + Number(value));
}

}  // namespace fr
