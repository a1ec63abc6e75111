#include "scheduler/flags.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include <glog/logging.h>

namespace parsimony::scheduler {
namespace {

bool IsDigit(char c) { return c >= '0' && c <= '9'; }

// Decimal integers only: strtoll alone would take leading blanks.
bool IsDecimalInteger(const std::string& t) {
  size_t i = (!t.empty() && (t[0] == '+' || t[0] == '-')) ? 1 : 0;
  if (i >= t.size()) return false;
  for (; i < t.size(); ++i) {
    if (!IsDigit(t[i])) return false;
  }
  return true;
}

// [+-] digits [. digits] [e [+-] digits], or [+-] . digits [...]: strtod
// alone would take hexadecimal ("0x10" = 16), "inf", "nan" and blanks.
bool IsDecimalNumber(const std::string& t) {
  size_t i = (!t.empty() && (t[0] == '+' || t[0] == '-')) ? 1 : 0;
  size_t digits = 0;
  while (i < t.size() && IsDigit(t[i])) ++i, ++digits;
  if (i < t.size() && t[i] == '.') {
    ++i;
    while (i < t.size() && IsDigit(t[i])) ++i, ++digits;
  }
  if (digits == 0) return false;
  if (i < t.size() && (t[i] == 'e' || t[i] == 'E')) {
    ++i;
    if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
    size_t exponent = 0;
    while (i < t.size() && IsDigit(t[i])) ++i, ++exponent;
    if (exponent == 0) return false;
  }
  return i == t.size();
}

std::string Shown(const std::string& text) {
  return text.empty() ? "''" : text;
}

Status OutOfBounds(const std::string& option, const std::string& text, const Bounds& b) {
  return InvalidArgument("--" + option + " " + Shown(text) + ": must be in " + b.Text());
}

Status ParseInt64(const std::string& option, const std::string& text, const Bounds& b,
                  int64_t* out) {
  if (!IsDecimalInteger(text)) {
    return InvalidArgument("--" + option + " " + Shown(text) +
                           ": not a decimal integer; give a whole number in " + b.Text());
  }
  errno = 0;
  const long long v = std::strtoll(text.c_str(), nullptr, 10);
  if (errno == ERANGE || !b.Contains(static_cast<double>(v))) {
    return OutOfBounds(option, text, b);
  }
  *out = v;
  return Status::Ok();
}

Status ParseDouble(const std::string& option, const std::string& text, const Bounds& b,
                   double* out) {
  if (!IsDecimalNumber(text)) {
    return InvalidArgument("--" + option + " " + Shown(text) +
                           ": not a decimal number; write it like 0.5 or 1e-3, in " + b.Text());
  }
  errno = 0;
  const double v = std::strtod(text.c_str(), nullptr);
  if (errno == ERANGE || !std::isfinite(v) || !b.Contains(v)) {
    return OutOfBounds(option, text, b);
  }
  *out = v;
  return Status::Ok();
}

bool IsWordChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

}  // namespace

namespace {
Bounds Interval(double lo, double hi, bool lo_open, bool hi_open) {
  Bounds b;
  b.lo = lo;
  b.hi = hi;
  b.lo_open = lo_open;
  b.hi_open = hi_open;
  return b;
}
}  // namespace

Bounds Bounds::Closed(double lo, double hi) { return Interval(lo, hi, false, false); }
Bounds Bounds::Open(double lo, double hi) { return Interval(lo, hi, true, true); }
Bounds Bounds::OpenClosed(double lo, double hi) { return Interval(lo, hi, true, false); }
Bounds Bounds::ClosedOpen(double lo, double hi) { return Interval(lo, hi, false, true); }

Bounds Bounds::Or(double value, std::string meaning) const {
  Bounds b = *this;
  b.has_special = true;
  b.special = value;
  b.special_meaning = std::move(meaning);
  return b;
}

bool Bounds::Contains(double v) const {
  if (has_special && v == special) return true;
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  return above && below;
}

std::string Bounds::Text() const {
  std::string t = std::string(lo_open ? "(" : "[") + FormatNumber(lo) + ", " + FormatNumber(hi) +
                  (hi_open ? ")" : "]");
  if (has_special) t += ", or " + FormatNumber(special) + " (" + special_meaning + ")";
  return t;
}

std::string FormatNumber(double v) {
  char buf[32];
  if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 1e16) {
    std::snprintf(buf, sizeof(buf), "%.0f", v);
  } else {
    std::snprintf(buf, sizeof(buf), "%.10g", v);
  }
  return buf;
}

FlagParser::FlagParser(std::string command, std::string usage)
    : command_(std::move(command)), usage_(std::move(usage)) {}

void FlagParser::Add(Flag flag) {
  CHECK(Find(flag.name) == nullptr) << "duplicate option --" << flag.name;
  flags_.push_back(std::move(flag));
}

void FlagParser::SetShortName(const std::string& name, char short_name) {
  for (Flag& f : flags_) {
    CHECK(f.short_name != short_name) << "duplicate option -" << short_name;
  }
  for (Flag& f : flags_) {
    if (f.name == name) {
      f.short_name = short_name;
      return;
    }
  }
  LOG(FATAL) << "no option --" << name;
}

void FlagParser::AddBool(const std::string& name, bool* target, std::string help) {
  Flag f;
  f.name = name;
  f.help = std::move(help);
  f.is_bool = true;
  f.default_text = *target ? "true" : "false";
  f.set = [target, name](const std::string& v) {
    if (v.empty() || v == "true" || v == "1" || v == "yes") {
      *target = true;
    } else if (v == "false" || v == "0" || v == "no") {
      *target = false;
    } else {
      return InvalidArgument("--" + name + "=" + v + ": expects true or false");
    }
    return Status::Ok();
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::AddInt(const std::string& name, int64_t* target, std::string help,
                        Bounds bounds, std::string field) {
  CHECK(bounds.Contains(static_cast<double>(*target)))
      << "--" << name << ": the default lies outside its bounds";
  Flag f;
  f.name = name;
  f.help = std::move(help);
  f.default_text = std::to_string(*target);
  f.bounds_text = bounds.Text();
  f.field = std::move(field);
  f.set = [target, name, bounds](const std::string& v) {
    return ParseInt64(name, v, bounds, target);
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::AddInt(const std::string& name, int* target, std::string help, Bounds bounds,
                        std::string field) {
  CHECK(bounds.lo >= INT32_MIN && bounds.hi <= INT32_MAX) << "--" << name << ": bounds too wide";
  CHECK(bounds.Contains(*target)) << "--" << name << ": the default lies outside its bounds";
  Flag f;
  f.name = name;
  f.help = std::move(help);
  f.default_text = std::to_string(*target);
  f.bounds_text = bounds.Text();
  f.field = std::move(field);
  f.set = [target, name, bounds](const std::string& v) {
    int64_t wide = 0;
    PARSIMONY_RETURN_IF_ERROR(ParseInt64(name, v, bounds, &wide));
    *target = static_cast<int>(wide);
    return Status::Ok();
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::AddDouble(const std::string& name, double* target, std::string help,
                           Bounds bounds, std::string field) {
  CHECK(bounds.Contains(*target)) << "--" << name << ": the default lies outside its bounds";
  Flag f;
  f.name = name;
  f.help = std::move(help);
  f.default_text = FormatNumber(*target);
  f.bounds_text = bounds.Text();
  f.field = std::move(field);
  f.set = [target, name, bounds](const std::string& v) {
    return ParseDouble(name, v, bounds, target);
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::AddString(const std::string& name, std::string* target, std::string help,
                           char short_name) {
  Flag f;
  f.name = name;
  f.short_name = short_name;
  f.help = std::move(help);
  f.default_text = target->empty() ? "" : "'" + *target + "'";
  f.set = [target, name](const std::string& v) {
    if (v.empty()) return InvalidArgument("--" + name + " '': an empty value; give a path");
    *target = v;
    return Status::Ok();
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::MapField(const std::string& field, const std::string& name) {
  extra_fields_.emplace_back(field, name);
}

void FlagParser::SetPositionals(const std::string& name, std::vector<std::string>* target,
                                int min_count, int max_count, std::string help) {
  positional_name_ = name;
  positionals_ = target;
  min_positionals_ = min_count;
  max_positionals_ = max_count;
  positional_help_ = std::move(help);
}

FlagParser::Flag* FlagParser::Find(const std::string& name) {
  for (auto& f : flags_) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

FlagParser::Flag* FlagParser::FindShort(char c) {
  for (auto& f : flags_) {
    if (f.short_name == c) return &f;
  }
  return nullptr;
}

bool FlagParser::WasSet(const std::string& name) const {
  for (const auto& f : flags_) {
    if (f.name == name) return f.was_set;
  }
  return false;
}

Status FlagParser::Parse(const std::vector<std::string>& args) {
  const std::string see = " (see 'parsimony " + command_ + " --help')";
  bool options_done = false;
  std::vector<std::string> positionals;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (options_done || arg == "-" || arg.empty() || arg[0] != '-') {
      if (arg.empty()) return InvalidArgument("an empty argument ''; give a path" + see);
      positionals.push_back(arg);
      continue;
    }
    if (arg == "--") {
      options_done = true;
      continue;
    }
    if (arg == "--help" || arg == "-h") {
      help_requested_ = true;
      return Status::Ok();
    }
    Flag* flag = nullptr;
    std::string value;
    bool has_value = false;
    if (arg.size() > 2 && arg[1] == '-') {
      std::string name = arg.substr(2);
      const size_t eq = name.find('=');
      if (eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        has_value = true;
      }
      flag = Find(name);
      if (!flag) {
        return InvalidArgument("unknown option --" + name + " for '" + command_ + "'" + see);
      }
    } else if (arg.size() == 2) {
      flag = FindShort(arg[1]);
      if (!flag) {
        return InvalidArgument("unknown option " + arg + " for '" + command_ + "'" + see);
      }
    } else {
      return InvalidArgument("malformed option '" + arg + "'" + see);
    }
    if (!flag->is_bool && !has_value) {
      if (i + 1 >= args.size()) {
        return InvalidArgument("--" + flag->name + " needs a value" + see);
      }
      value = args[++i];
    }
    PARSIMONY_RETURN_IF_ERROR(flag->set(value));
    flag->was_set = true;
  }
  if (static_cast<int>(positionals.size()) < min_positionals_) {
    return InvalidArgument("'" + command_ + "' needs " + positional_name_ + see);
  }
  if (max_positionals_ >= 0 && static_cast<int>(positionals.size()) > max_positionals_) {
    return InvalidArgument("'" + command_ + "' takes at most " +
                           std::to_string(max_positionals_) + " " + positional_name_ +
                           ", got '" + positionals.back() + "' too" + see);
  }
  if (positionals_) *positionals_ = positionals;
  return Status::Ok();
}

std::string FlagParser::UserTerms(const std::string& message) const {
  std::vector<std::pair<std::string, std::string>> fields = extra_fields_;
  for (const Flag& f : flags_) {
    if (!f.field.empty()) fields.emplace_back(f.field, f.name);
  }
  std::string out = message;
  for (const auto& [field, name] : fields) {
    size_t pos = 0;
    while ((pos = out.find(field, pos)) != std::string::npos) {
      const size_t end = pos + field.size();
      if ((pos > 0 && IsWordChar(out[pos - 1])) || (end < out.size() && IsWordChar(out[end]))) {
        pos = end;
        continue;
      }
      std::string replacement = "--" + name;
      size_t replaced_end = end;
      // "Field = value rule" reads "--flag value: rule".
      if (out.compare(end, 3, " = ") == 0) {
        const size_t value_begin = end + 3;
        size_t value_end = out.find(' ', value_begin);
        if (value_end == std::string::npos) value_end = out.size();
        std::string value = out.substr(value_begin, value_end - value_begin);
        char* parse_end = nullptr;
        const double v = std::strtod(value.c_str(), &parse_end);
        if (!value.empty() && *parse_end == '\0') value = FormatNumber(v);
        replacement += " " + value + ":";
        replaced_end = value_end;
      }
      out.replace(pos, replaced_end - pos, replacement);
      pos += replacement.size();
    }
  }
  return out;
}

std::string FlagParser::Help() const {
  std::ostringstream out;
  out << "usage: " << usage_ << "\n";
  if (!positional_help_.empty()) {
    out << "\n  " << positional_name_ << "\n      " << positional_help_ << "\n";
  }
  out << "\noptions:\n";
  for (const auto& f : flags_) {
    out << "  ";
    if (f.short_name) out << "-" << f.short_name << ", ";
    out << "--" << f.name << (f.is_bool ? "" : " VALUE");
    out << "\n      " << f.help;
    if (!f.bounds_text.empty()) {
      out << " (in " << f.bounds_text << "; default " << f.default_text << ")";
    } else if (!f.is_bool && !f.default_text.empty()) {
      out << " (default " << f.default_text << ")";
    }
    out << "\n";
  }
  out << "  -h, --help\n      this text\n";
  return out.str();
}

nlohmann::json FlagParser::Values() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& f : flags_) j[f.name] = f.get();
  if (positionals_) j[positional_name_] = *positionals_;
  return j;
}

}  // namespace parsimony::scheduler
