// JSON files: run reports, options written next to outputs, and anything
// else Parsimony keeps as JSON. Thin wrappers over nlohmann::json that add
// atomic writes and one-line errors naming the file.
#ifndef PARSIMONY_IO_JSON_REPORT_H_
#define PARSIMONY_IO_JSON_REPORT_H_

#include <nlohmann/json.hpp>
#include <string>

#include "engine/status.h"

namespace parsimony::io {

// Writes `value` to `path` pretty-printed (2-space indent) with a trailing
// newline, through WriteFileAtomically (its errors apply). Strings that are
// not valid UTF-8 are written with U+FFFD in place of the bad bytes rather
// than failing the report. Thread-safe.
Status WriteJson(const std::string& path, const nlohmann::json& value);

// Reads and parses the JSON file at `path`. Errors: those of ReadFile, and
// kDataLoss for a syntax error, whose message gives the file, the line and
// column and byte offset of the error, and what the parser expected.
// Thread-safe.
StatusOr<nlohmann::json> ReadJson(const std::string& path);

// As ReadJson, from text; `name_for_messages` stands for the file.
StatusOr<nlohmann::json> ParseJson(const std::string& text,
                                   const std::string& name_for_messages);

}  // namespace parsimony::io

#endif  // PARSIMONY_IO_JSON_REPORT_H_
