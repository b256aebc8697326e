#include "command_line.h"

#include "robot/robot.h"
#include "util/build_info.h"
#include "util/errors.h"
#include "util/resources.h"

#include <algorithm>
#include <iostream>
#include <sstream>

namespace hyperservo::cli {

namespace {

std::string& typedCommandStorage() {
  static std::string text;
  return text;
}

// The command the user named: the deepest subcommand CLI11 selected.
const CLI::App* selectedCommand(const CLI::App& root) {
  const CLI::App* command = &root;
  while (!command->get_subcommands().empty()) command = command->get_subcommands().front();
  return command;
}

bool hasDeclaredSubcommands(const CLI::App& command) {
  return !command.get_subcommands([](const CLI::App*) { return true; }).empty();
}

void collectLeaves(const CLI::App& command, std::vector<const CLI::App*>& leaves) {
  for (const CLI::App* sub : command.get_subcommands([](const CLI::App* c) { return !c->get_group().empty(); })) {
    if (hasDeclaredSubcommands(*sub)) {
      collectLeaves(*sub, leaves);
    } else {
      leaves.push_back(sub);
    }
  }
}

// Defaults inside the resource folder (the default camera) are shown as
// resources/..., not as this machine's absolute path, so help and docs/cli.md
// read the same everywhere.
void showResourceDefaultsPortably(CLI::App& command) {
  const std::string prefix = resourcePath("");
  for (CLI::Option* option : command.get_options()) {
    const std::string shown = option->get_default_str();
    if (!prefix.empty() && shown.rfind(prefix, 0) == 0) {
      option->default_str("resources/" + shown.substr(prefix.size()));
    }
  }
  for (CLI::App* sub : command.get_subcommands([](CLI::App*) { return true; })) showResourceDefaultsPortably(*sub);
}

// A command's --help text, whichever command the user ran (CLI11's help()
// would answer for the selected one).
std::string helpOf(const CLI::App& command) {
  return command.get_formatter()->make_help(&command, commandPath(command), CLI::AppFormatMode::Normal);
}

}  // namespace

const std::string& typedCommand() { return typedCommandStorage(); }

std::string commandPath(const CLI::App& command) {
  if (!command.get_parent()) return command.get_name();
  return commandPath(*command.get_parent()) + " " + command.get_name();
}

std::string versionLine() { return std::string("hyperservo ") + projectVersion() + " (commit " + sourceCommit() + ")"; }

CLI::Option* addProgressOption(CLI::App* command, std::string& mode) {
  return command
      ->add_option("--progress", mode,
                   "bar: a bar with rate and time left on a terminal, a line every 10 s otherwise; "
                   "jsonl: JSON lines on stdout; none")
      ->check(CLI::IsMember({"bar", "jsonl", "none"}));
}

CLI::Option* addThreadsOption(CLI::App* command, int& threads) {
  return command->add_option("--threads", threads, "LibTorch's threads; 0 leaves its default (one per core)")
      ->check(CLI::Range(0, 1024));
}

std::string messageNamingFlags(const CLI::App& command, const InputError& error) {
  if (error.field().empty()) return error.what();
  std::string flag = "--" + error.field();
  std::replace(flag.begin(), flag.end(), '_', '-');
  // A field this command has no flag for (one read from a file) keeps its name.
  return command.get_option_no_throw(flag) ? flag + error.rest() : error.what();
}

CLI::Option* addSeedOption(CLI::App* command, std::uint64_t& seed, const std::string& help) {
  return command->add_option("--seed", seed, help)->check(CLI::Range(std::uint64_t{0}, std::uint64_t{1} << 62));
}

CLI::Option* addSceneOption(CLI::App* command, SceneKind& kind, const std::string& help) {
  CLI::Option* option = command->add_option_function<std::string>(
      "--scene", [&kind](const std::string& text) { kind = sceneKindNamed(text); }, help);
  option->check(CLI::IsMember(sceneKindNames()))->default_str(sceneKindName(kind));
  return option;
}

CLI::App* addCommandGroup(CommandLine& cli, const std::string& name, const std::string& description,
                          const std::string& expected) {
  CLI::App* group = cli.root().add_subcommand(name, description);
  group->allow_extras();
  cli.onRun(group, [group, expected]() -> int {
    const std::vector<std::string> rest = group->remaining();
    throw InputError(expected + (rest.empty() ? std::string() : ", got \"" + rest.front() + "\""));
  });
  return group;
}

CommandLine::CommandLine()
    : root_(std::make_unique<CLI::App>(
          "HyperServo: visual servoing to any desired pose with a hyper-network controller (HPN-NC).\n"
          "With no command, the workbench opens.",
          "hyperservo")) {
  root_->option_defaults()->always_capture_default();
  root_->get_formatter()->column_width(36);
  root_->set_version_flag("--version", versionLine(), "the version and the git commit it was built from");
  root_->footer(
      "Exit codes: 0 done, 1 failure, 2 bad input, 130 stopped (Ctrl-C).\n"
      "Each command answers --help, e.g. hyperservo eval --help.");
  declareEval(*this);
  declareTrain(*this);
  declareInfo(*this);
  declareBench(*this);
  declareRender(*this);
  declareMerge(*this);
  declareDetect(*this);
  declareRobotCommands(*this);
  declareCalibrate(*this);
  declareCamera(*this);
  declareGui(*this);
  // Hidden: writes docs/cli.md, which a test checks against these declarations.
  CLI::App* reference = root_->add_subcommand("cli-reference", "this command line's reference, as Markdown")->group("");
  onRun(reference, [this] {
    std::cout << markdownReference();
    return 0;
  });
  // Unknown words are reported below in our own words, naming the command.
  root_->allow_extras();
  showResourceDefaultsPortably(*root_);
}

void CommandLine::onRun(CLI::App* command, CommandAction action) { actions_.emplace_back(command, std::move(action)); }

std::vector<const CLI::App*> CommandLine::leafCommands() const {
  std::vector<const CLI::App*> leaves;
  collectLeaves(*root_, leaves);
  return leaves;
}

std::string CommandLine::markdownReference() const {
  std::ostringstream out;
  out << "# Command-line reference\n\n"
      << "Generated from the parser's declarations by `hyperservo cli-reference > docs/cli.md`; a test checks\n"
      << "that this file matches them. Every command also answers `--help`.\n\n"
      << "## hyperservo\n\n```text\n"
      << helpOf(*root_) << "```\n";
  std::vector<const CLI::App*> commands;
  std::function<void(const CLI::App&)> walk = [&](const CLI::App& command) {
    for (const CLI::App* sub : command.get_subcommands([](const CLI::App* c) { return !c->get_group().empty(); })) {
      commands.push_back(sub);
      walk(*sub);
    }
  };
  walk(*root_);
  for (const CLI::App* command : commands) {
    out << "\n## " << commandPath(*command) << "\n\n```text\n" << helpOf(*command) << "```\n";
  }
  return out.str();
}

int CommandLine::run(int argc, char** argv) {
  std::vector<std::string> words(argv + 1, argv + argc);
  if (words.size() == 1 && words[0] == "help") words[0] = "--help";
  std::string& typed = typedCommandStorage();
  typed = "hyperservo";
  for (const std::string& w : words) typed += " " + w;

  try {
    std::vector<std::string> reversed(words.rbegin(), words.rend());
    root_->parse(reversed);
  } catch (const CLI::ExtrasError&) {
    // CLI11 lists the unknown words; name the first, in the user's order.
    const CLI::App* command = selectedCommand(*root_);
    const std::vector<std::string> extra = command->remaining();
    std::cerr << commandPath(*command) << ": " << (extra.empty() ? std::string("?") : extra.front())
              << ": unknown option for this command; see " << commandPath(*command) << " --help\n";
    return 2;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return root_->exit(e);  // --help, --version
    const CLI::App* command = selectedCommand(*root_);
    std::cerr << commandPath(*command) << ": " << e.what() << "\n"
              << "see " << commandPath(*command) << " --help\n";
    return 2;
  }
  const CLI::App* command = selectedCommand(*root_);
  const std::string where = commandPath(*command);
  const std::vector<std::string> extra = root_->remaining(true);
  if (command == root_.get() && !extra.empty()) {
    std::cerr << "hyperservo: unknown command \"" << extra.front() << "\"; see hyperservo --help\n";
    return 2;
  }
  if (!extra.empty() && !hasDeclaredSubcommands(*command)) {
    std::cerr << where << ": " << extra.front() << ": unknown option for this command; see " << where << " --help\n";
    return 2;
  }
  for (const auto& [declared, action] : actions_) {
    if (declared != command) continue;
    try {
      return action();
    } catch (const InputError& e) {
      std::cerr << where << ": " << messageNamingFlags(*command, e) << "\n";
      return 2;
    } catch (const RobotError& e) {
      std::cerr << where << ": robot: " << e.what() << "\n";
      return 1;
    } catch (const std::exception& e) {
      std::cerr << where << ": error: " << e.what() << "\n";
      return 1;
    }
  }
  std::cerr << where << ": nothing to run; see " << where << " --help\n";
  return 2;
}

}  // namespace hyperservo::cli
