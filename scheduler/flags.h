// Command-line options of one subcommand: declared once with a target, a
// default (the target's initial value), the values it may take and a help
// line; parsed into the targets; listed back as JSON for the report ("the
// options actually used").
//
// Every numeric option has Bounds, checked as it is parsed, so that a value
// outside them is refused in the flag's own words ("--lambda 1.5: must be in
// [0, 1]") before any model sees it. Numbers are decimal only: "0x10",
// "inf", "nan" and " 5" are refused.
//
// An option that sets a field of a model's options struct names that field
// (e.g. "EnergyOptions.lambda"); UserTerms() rewrites any message that names
// the field so that it names the flag instead. That is the one mapping from
// option fields to flags every command uses.
#ifndef PARSIMONY_SCHEDULER_FLAGS_H_
#define PARSIMONY_SCHEDULER_FLAGS_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/status.h"

namespace parsimony::scheduler {

// The values a numeric option may take: an interval and at most one special
// value outside it with its meaning (-1: "all cores").
struct Bounds {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  bool has_special = false;
  double special = 0;
  std::string special_meaning;

  static Bounds Closed(double lo, double hi);      // [lo, hi]
  static Bounds Open(double lo, double hi);        // (lo, hi)
  static Bounds OpenClosed(double lo, double hi);  // (lo, hi]
  static Bounds ClosedOpen(double lo, double hi);  // [lo, hi)
  // The same interval, plus `value` meaning `meaning`.
  Bounds Or(double value, std::string meaning) const;

  bool Contains(double v) const;
  // "[0, 1]", "[1, 256], or -1 (one per core)".
  std::string Text() const;
};

// `v` as a user would write it: integers without a decimal point, others
// with up to 10 significant digits ("-1", "0.25", "1e-05").
std::string FormatNumber(double v);

class FlagParser {
 public:
  // `usage` is the synopsis line shown by Help(), e.g.
  // "parsimony check IMAGE [options]".
  FlagParser(std::string command, std::string usage);

  // Long options are "--name VALUE" or "--name=VALUE"; `short_name` ('o')
  // adds "-o VALUE". Booleans take no value ("--quiet") and accept
  // "--quiet=false". `field`, when given, is the options-struct field the
  // flag sets, as the struct's Check() names it ("EnergyOptions.lambda").
  void AddBool(const std::string& name, bool* target, std::string help);
  void AddInt(const std::string& name, int64_t* target, std::string help, Bounds bounds,
              std::string field = "");
  void AddInt(const std::string& name, int* target, std::string help, Bounds bounds,
              std::string field = "");
  void AddDouble(const std::string& name, double* target, std::string help, Bounds bounds,
                 std::string field = "");
  // An empty value is refused: "-o ''" is a mistake, not "no output".
  void AddString(const std::string& name, std::string* target, std::string help,
                 char short_name = 0);
  // Gives an option added earlier a one-letter form ("-j 4" for --jobs).
  void SetShortName(const std::string& name, char short_name);
  // Names a field that no flag sets but that a flag stands for in messages
  // (ImageLoadOptions.max_pixels for --max-pixels, set through a copy).
  void MapField(const std::string& field, const std::string& name);
  // Positional arguments, in order, into `target`; at least `min_count`.
  void SetPositionals(const std::string& name, std::vector<std::string>* target,
                      int min_count, int max_count, std::string help);

  // Parses `args` (without the program and command names). Errors are one
  // line naming the option and saying what was expected. "--help" or "-h"
  // sets help_requested() and stops parsing successfully.
  Status Parse(const std::vector<std::string>& args);
  bool help_requested() const { return help_requested_; }
  // Whether the option was given on the command line.
  bool WasSet(const std::string& name) const;

  // `message` with every mapped field named by its flag:
  // "EnergyOptions.lambda = 1.5 must be in [0, 1]" becomes
  // "--lambda 1.5: must be in [0, 1]", numbers written by FormatNumber.
  std::string UserTerms(const std::string& message) const;

  std::string Help() const;
  // Every option's final value, by name (positionals under their name).
  nlohmann::json Values() const;

 private:
  struct Flag {
    std::string name;
    char short_name = 0;
    std::string help;
    bool is_bool = false;
    std::string default_text;
    std::string bounds_text;
    std::string field;
    std::function<Status(const std::string&)> set;
    std::function<nlohmann::json()> get;
    bool was_set = false;
  };
  Flag* Find(const std::string& name);
  Flag* FindShort(char c);
  void Add(Flag flag);

  std::string command_, usage_;
  std::deque<Flag> flags_;
  std::vector<std::pair<std::string, std::string>> extra_fields_;  // field, flag name
  std::string positional_name_, positional_help_;
  std::vector<std::string>* positionals_ = nullptr;
  int min_positionals_ = 0, max_positionals_ = 0;
  bool help_requested_ = false;
};

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_FLAGS_H_
