// Command-line options of one subcommand: declared once with a target, a
// default (the target's initial value) and a help line; parsed into the
// targets; listed back as JSON for the report ("the options actually used").
#ifndef PARSIMONY_SCHEDULER_FLAGS_H_
#define PARSIMONY_SCHEDULER_FLAGS_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/status.h"

namespace parsimony::scheduler {

class FlagParser {
 public:
  // `usage` is the synopsis line shown by Help(), e.g.
  // "parsimony check IMAGE [options]".
  FlagParser(std::string command, std::string usage);

  // Long options are "--name VALUE" or "--name=VALUE"; `short_name` ('o')
  // adds "-o VALUE". Booleans take no value ("--quiet") and accept
  // "--quiet=false".
  void AddBool(const std::string& name, bool* target, std::string help);
  void AddInt(const std::string& name, int64_t* target, std::string help,
              char short_name = 0);
  void AddInt(const std::string& name, int* target, std::string help,
              char short_name = 0);
  void AddDouble(const std::string& name, double* target, std::string help,
                 char short_name = 0);
  void AddString(const std::string& name, std::string* target, std::string help,
                 char short_name = 0);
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
    std::function<Status(const std::string&)> set;
    std::function<nlohmann::json()> get;
    bool was_set = false;
  };
  Flag* Find(const std::string& name);
  Flag* FindShort(char c);
  void Add(Flag flag);

  std::string command_, usage_;
  std::vector<Flag> flags_;
  std::string positional_name_, positional_help_;
  std::vector<std::string>* positionals_ = nullptr;
  int min_positionals_ = 0, max_positionals_ = 0;
  bool help_requested_ = false;
};

}  // namespace parsimony::scheduler

#endif  // PARSIMONY_SCHEDULER_FLAGS_H_
