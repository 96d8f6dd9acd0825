#pragma once
// The flowput command's subcommands. Each takes its arguments after the subcommand's name,
// returns the exit status, and throws UsageError for bad arguments (printed with the usage) or
// InputError for bad input files (printed as "flowput: <where>: <what>").
//
// A subcommand registers itself from its own cmd_*.cpp, so that modules add commands without
// touching main.cpp:
//
//   FLOWPUT_COMMAND(touches, "touches", "touches DIR --model NAME=FILE ... [--out F]", "touch events of a scene",
//                   50, run_touches);
//
// A name of two words ("eval touch") is a sub-subcommand: `flowput eval touch ...` runs it with the
// arguments after both words. `order` sorts the usage text.
#include <stdexcept>
#include <string>
#include <vector>

namespace flowput::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The value after the flag args[i]: moves i onto it; throws UsageError("<flag> needs a value")
// when the flag is last.
const std::string& flag_value(const std::vector<std::string>& args, size_t& i);
int parse_int(const std::string& text, const std::string& flag, long long lo, long long hi);
// "a,b,c": exactly n comma-separated numbers for `flag`; throws UsageError naming the flag.
std::vector<float> parse_floats(const std::string& text, const std::string& flag, size_t n);

using CommandFn = int (*)(const std::vector<std::string>& args);

struct Command {
  std::string name;      // "track", or two words: "eval track"
  std::string synopsis;  // the usage line after "flowput "
  std::string summary;   // what it does, a few words
  int order = 100;       // position in the usage text
  CommandFn run = nullptr;
};

// Registers at static-initialisation time; returns true (for the registration variable).
bool register_command(Command c);
const std::vector<Command>& commands();

#define FLOWPUT_COMMAND(id, name, synopsis, summary, order, fn) \
  static const bool flowput_command_registered_##id = ::flowput::cli::register_command({name, synopsis, summary, order, fn})

int run_sim(const std::vector<std::string>& args);
int run_models(const std::vector<std::string>& args);
int run_track(const std::vector<std::string>& args);
int run_eval_track(const std::vector<std::string>& args);

}  // namespace flowput::cli
