// flowput: the command line of the FlowPut framework. The subcommands register themselves
// (commands.hpp); this file finds the one asked for and reports its errors.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "core/error.hpp"

namespace flowput::cli {

namespace {
std::vector<Command>& registry() {
  static std::vector<Command> r;
  return r;
}
}  // namespace

bool register_command(Command c) {
  registry().push_back(std::move(c));
  std::stable_sort(registry().begin(), registry().end(), [](const Command& a, const Command& b) { return a.order < b.order; });
  return true;
}

const std::vector<Command>& commands() { return registry(); }

const std::string& flag_value(const std::vector<std::string>& args, size_t& i) {
  if (i + 1 >= args.size()) throw UsageError(args[i] + " needs a value");
  return args[++i];
}

int parse_int(const std::string& text, const std::string& flag, long long lo, long long hi) {
  size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || text.empty()) throw UsageError(flag + " expects an integer, got '" + text + "'");
  if (v < lo || v > hi) throw UsageError(flag + " must be in " + std::to_string(lo) + ".." + std::to_string(hi));
  return static_cast<int>(v);
}

std::vector<float> parse_floats(const std::string& text, const std::string& flag, size_t n) {
  std::vector<float> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    size_t used = 0;
    try {
      v.push_back(std::stof(item, &used));
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size()) throw UsageError(flag + " expects numbers, got '" + text + "'");
  }
  if (v.size() != n) throw UsageError(flag + " expects " + std::to_string(n) + " comma-separated numbers, got '" + text + "'");
  return v;
}

}  // namespace flowput::cli

namespace {

std::string usage() {
  std::string u = "usage: flowput COMMAND [ARGS]\n\nCommands:\n";
  size_t width = 0;
  for (const auto& c : flowput::cli::commands()) width = std::max(width, c.synopsis.size());
  width = std::min<size_t>(width, 56);
  for (const auto& c : flowput::cli::commands()) {
    std::string line = "  " + c.synopsis;
    if (c.synopsis.size() > width) line += "\n  " + std::string(width, ' ');
    else line += std::string(width - c.synopsis.size(), ' ');
    u += line + "  " + c.summary + "\n";
  }
  return u + "\nRun 'flowput COMMAND --help' for a command's options.\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "-h" || std::string(argv[1]) == "--help") {
    std::fputs(usage().c_str(), argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  std::string cmd = argv[1];
  int first_arg = 2;
  const flowput::cli::Command* found = nullptr;
  for (const auto& c : flowput::cli::commands()) {
    if (argc > 2 && c.name == cmd + " " + argv[2]) {  // a two-word command wins
      found = &c;
      first_arg = 3;
      break;
    }
  }
  if (!found) {
    for (const auto& c : flowput::cli::commands())
      if (c.name == cmd) found = &c;
  }
  if (!found) {
    bool is_group = false;
    for (const auto& c : flowput::cli::commands()) is_group |= c.name.rfind(cmd + " ", 0) == 0;
    if (is_group) std::fprintf(stderr, "flowput %s: expects one of:\n", cmd.c_str());
    else std::fprintf(stderr, "flowput: unknown command '%s'\n\n", cmd.c_str());
    if (is_group) {
      for (const auto& c : flowput::cli::commands())
        if (c.name.rfind(cmd + " ", 0) == 0) std::fprintf(stderr, "  flowput %s\n", c.synopsis.c_str());
    } else {
      std::fputs(usage().c_str(), stderr);
    }
    return 2;
  }
  cmd = found->name;
  const std::vector<std::string> args(argv + first_arg, argv + argc);
  try {
    return found->run(args);
  } catch (const flowput::cli::UsageError& e) {
    std::fprintf(stderr, "flowput %s: %s\n", cmd.c_str(), e.what());
    return 2;
  } catch (const flowput::InputError& e) {
    std::fprintf(stderr, "flowput: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "flowput %s: error: %s\n", cmd.c_str(), e.what());
    return 1;
  }
}
