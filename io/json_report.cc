#include "io/json_report.h"

#include <algorithm>
#include <string>

#include <cstdio>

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

std::string JsonLine(const nlohmann::json& value) {
  return value.dump(-1, ' ', /*ensure_ascii=*/false, nlohmann::json::error_handler_t::replace);
}

size_t Utf8SequenceLength(const std::string& s, size_t i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = byte(i);
  if (c < 0x80) return 1;
  size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;
    if (c == 0xED) hi = 0x9F;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  if (byte(i + 1) < lo || byte(i + 1) > hi) return 0;
  for (size_t k = 2; k < n; ++k) {
    if (byte(i + k) < 0x80 || byte(i + k) > 0xBF) return 0;
  }
  return n;
}

std::string EscapeInvalidUtf8(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size();) {
    const size_t n = Utf8SequenceLength(s, i);
    if (n == 0) {
      char buf[5];
      std::snprintf(buf, sizeof(buf), "\\x%02X", static_cast<unsigned char>(s[i]));
      out += buf;
      ++i;
      continue;
    }
    if (n == 1 && s[i] == '\\') out += '\\';
    out.append(s, i, n);
    i += n;
  }
  return out;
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
