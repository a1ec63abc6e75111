#include "scheduler/flags.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace parsimony::scheduler {
namespace {

Status ParseInt64(const std::string& option, const std::string& text,
                  int64_t* out) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno == ERANGE) {
    return InvalidArgument("option --" + option + " expects an integer, got '" +
                           text + "'");
  }
  *out = v;
  return Status::Ok();
}

Status ParseDouble(const std::string& option, const std::string& text,
                   double* out) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    return InvalidArgument("option --" + option + " expects a number, got '" +
                           text + "'");
  }
  *out = v;
  return Status::Ok();
}

}  // namespace

FlagParser::FlagParser(std::string command, std::string usage)
    : command_(std::move(command)), usage_(std::move(usage)) {}

void FlagParser::Add(Flag flag) {
  CHECK(Find(flag.name) == nullptr) << "duplicate option --" << flag.name;
  flags_.push_back(std::move(flag));
}

void FlagParser::AddBool(const std::string& name, bool* target,
                         std::string help) {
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
      return InvalidArgument("option --" + name + " expects true or false, got '" + v + "'");
    }
    return Status::Ok();
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::AddInt(const std::string& name, int64_t* target,
                        std::string help, char short_name) {
  Flag f;
  f.name = name;
  f.short_name = short_name;
  f.help = std::move(help);
  f.default_text = std::to_string(*target);
  f.set = [target, name](const std::string& v) {
    return ParseInt64(name, v, target);
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::AddInt(const std::string& name, int* target, std::string help,
                        char short_name) {
  Flag f;
  f.name = name;
  f.short_name = short_name;
  f.help = std::move(help);
  f.default_text = std::to_string(*target);
  f.set = [target, name](const std::string& v) {
    int64_t wide = 0;
    PARSIMONY_RETURN_IF_ERROR(ParseInt64(name, v, &wide));
    if (wide < INT32_MIN || wide > INT32_MAX) {
      return InvalidArgument("option --" + name + " = " + v + " is out of range");
    }
    *target = static_cast<int>(wide);
    return Status::Ok();
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::AddDouble(const std::string& name, double* target,
                           std::string help, char short_name) {
  Flag f;
  f.name = name;
  f.short_name = short_name;
  f.help = std::move(help);
  std::ostringstream d;
  d << *target;
  f.default_text = d.str();
  f.set = [target, name](const std::string& v) {
    return ParseDouble(name, v, target);
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::AddString(const std::string& name, std::string* target,
                           std::string help, char short_name) {
  Flag f;
  f.name = name;
  f.short_name = short_name;
  f.help = std::move(help);
  f.default_text = target->empty() ? "" : "'" + *target + "'";
  f.set = [target](const std::string& v) {
    *target = v;
    return Status::Ok();
  };
  f.get = [target] { return nlohmann::json(*target); };
  Add(std::move(f));
}

void FlagParser::SetPositionals(const std::string& name,
                                std::vector<std::string>* target, int min_count,
                                int max_count, std::string help) {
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
        return InvalidArgument("unknown option --" + name + " for '" +
                               command_ + "'" + see);
      }
    } else if (arg.size() == 2) {
      flag = FindShort(arg[1]);
      if (!flag) {
        return InvalidArgument("unknown option " + arg + " for '" + command_ +
                               "'" + see);
      }
    } else {
      return InvalidArgument("malformed option '" + arg + "'" + see);
    }
    if (!flag->is_bool && !has_value) {
      if (i + 1 >= args.size()) {
        return InvalidArgument("option --" + flag->name + " needs a value" + see);
      }
      value = args[++i];
    }
    PARSIMONY_RETURN_IF_ERROR(flag->set(value));
    flag->was_set = true;
  }
  if (static_cast<int>(positionals.size()) < min_positionals_) {
    return InvalidArgument("'" + command_ + "' needs " + positional_name_ + see);
  }
  if (max_positionals_ >= 0 &&
      static_cast<int>(positionals.size()) > max_positionals_) {
    return InvalidArgument("'" + command_ + "' takes at most " +
                           std::to_string(max_positionals_) + " " +
                           positional_name_ + ", got '" + positionals.back() +
                           "' too" + see);
  }
  if (positionals_) *positionals_ = positionals;
  return Status::Ok();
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
    if (!f.is_bool && !f.default_text.empty()) {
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
