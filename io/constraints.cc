#include "io/constraints.h"

#include <nlohmann/json.hpp>

#include "io/file_util.h"
#include "io/json_report.h"

namespace parsimony::io {
namespace {

Status Bad(const std::string& name, const std::string& what) {
  return InvalidArgument("constraints file " + name + ": " + what +
                         " (expected {\"merge\": [[a, b], ...], \"split\": [[a, b], ...], "
                         "\"freeze\": [id, ...]} with segment ids >= 0)");
}

bool IsId(const nlohmann::json& v) {
  return v.is_number_integer() && v.get<int64_t>() >= 0 && v.get<int64_t>() < (1 << 30);
}

}  // namespace

StatusOr<CurveConstraints> ParseCurveConstraints(const std::string& text,
                                                 const std::string& name) {
  StatusOr<nlohmann::json> parsed = ParseJson(text, name);
  if (!parsed.ok()) return parsed.status();
  const nlohmann::json& j = *parsed;
  if (!j.is_object()) return Bad(name, "the top level is not an object");
  CurveConstraints c;
  for (const auto& [key, value] : j.items()) {
    if (key == "merge" || key == "split") {
      if (!value.is_array()) return Bad(name, "\"" + key + "\" is not an array");
      for (size_t i = 0; i < value.size(); ++i) {
        const auto& pair = value[i];
        if (!pair.is_array() || pair.size() != 2 || !IsId(pair[0]) || !IsId(pair[1])) {
          return Bad(name, "\"" + key + "\"[" + std::to_string(i) + "] is not a pair of ids");
        }
        (key == "merge" ? c.merge : c.split)
            .emplace_back(pair[0].get<int>(), pair[1].get<int>());
      }
    } else if (key == "freeze") {
      if (!value.is_array()) return Bad(name, "\"freeze\" is not an array");
      for (size_t i = 0; i < value.size(); ++i) {
        if (!IsId(value[i])) {
          return Bad(name, "\"freeze\"[" + std::to_string(i) + "] is not an id");
        }
        c.freeze.push_back(value[i].get<int>());
      }
    } else {
      return Bad(name, "unknown key \"" + key + "\"");
    }
  }
  return c;
}

StatusOr<CurveConstraints> ReadCurveConstraints(const std::string& path) {
  StatusOr<std::string> text = ReadFile(path);
  if (!text.ok()) return text.status();
  return ParseCurveConstraints(*text, internal::QuotePath(path));
}

}  // namespace parsimony::io
