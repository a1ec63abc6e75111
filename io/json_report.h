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

// `value` on one line (JSON lines: journals, progress events). Like
// WriteJson, strings that are not valid UTF-8 (file names need not be) get
// U+FFFD for the bad bytes instead of an exception.
std::string JsonLine(const nlohmann::json& value);

// Length of the well-formed UTF-8 sequence at s[i] (i < s.size()), or 0
// (overlong forms, surrogates and code points above U+10FFFF are not well
// formed).
size_t Utf8SequenceLength(const std::string& s, size_t i);

// `s` with every byte that is not part of well-formed UTF-8 written as
// \xNN (and a backslash as \\), so that any file name becomes a distinct
// JSON string: keys that must tell names apart use it.
std::string EscapeInvalidUtf8(const std::string& s);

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
