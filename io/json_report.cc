#include "io/json_report.h"

#include <algorithm>
#include <string>

#include "io/file_util.h"

namespace parsimony::io {

Status WriteJson(const std::string& path, const nlohmann::json& value) {
  std::string text;
  try {
    text = value.dump(2, ' ', /*ensure_ascii=*/false,
                      nlohmann::json::error_handler_t::replace);
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgument("cannot write JSON " + internal::QuotePath(path) +
                           ": " + e.what());
  }
  text += '\n';
  return WriteFileAtomically(path, text);
}

StatusOr<nlohmann::json> ParseJson(const std::string& text,
                                   const std::string& name_for_messages) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the 1-based offset of the character where parsing failed;
    // line and column are computed here rather than taken from e.what(),
    // whose wording differs between nlohmann versions.
    size_t line = 1, column = 1;
    const size_t end = std::min(e.byte > 0 ? e.byte - 1 : 0, text.size());
    for (size_t i = 0; i < end; ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    // what() is "[json.exception.parse_error.101] parse error at line L,
    // column C: <reason>"; keep the reason. The parser escapes control
    // characters in it, so it is one line.
    std::string reason = e.what();
    const size_t colon = reason.find(": ");
    if (colon != std::string::npos) reason = reason.substr(colon + 2);
    for (char& c : reason) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    return DataLoss("invalid JSON in " +
                    internal::QuotePath(name_for_messages) + " at line " +
                    std::to_string(line) + ", column " +
                    std::to_string(column) + " (byte " +
                    std::to_string(e.byte) + "): " + reason);
  } catch (const nlohmann::json::exception& e) {
    return DataLoss("invalid JSON in " +
                    internal::QuotePath(name_for_messages) + ": " + e.what());
  }
}

StatusOr<nlohmann::json> ReadJson(const std::string& path) {
  StatusOr<std::string> text = ReadFile(path);
  if (!text.ok()) return text.status();
  return ParseJson(*text, path);
}

}  // namespace parsimony::io
