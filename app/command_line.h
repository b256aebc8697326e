#pragma once
// The `hyperservo` command line, declared with CLI11: every command and flag
// carries its help, default and range, so `--help` at any level lists them.
//
//   CommandLine cli;                 // declares every command
//   return cli.run(argc, argv);      // 0 done, 1 failure, 2 bad input, 130 stopped

#include "render/scene_kind.h"
#include "util/errors.h"

#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace hyperservo::cli {

// What a command does once its flags are parsed; returns the exit code.
using CommandAction = std::function<int()>;

class CommandLine {
 public:
  CommandLine();
  int run(int argc, char** argv);

  CLI::App& root() { return *root_; }
  const CLI::App& root() const { return *root_; }
  // Runs `action` when `command` is the one the user named.
  void onRun(CLI::App* command, CommandAction action);
  // docs/cli.md: each command's --help, from these declarations.
  std::string markdownReference() const;
  // Every command that runs (not the groups such as `train`, nor hidden ones), in declaration order.
  std::vector<const CLI::App*> leafCommands() const;

 private:
  std::unique_ptr<CLI::App> root_;
  std::vector<std::pair<CLI::App*, CommandAction>> actions_;
};

// The words the user typed after `hyperservo`, joined: frozen into run folders and models.
const std::string& typedCommand();
// "hyperservo train controller" for the train controller subcommand.
std::string commandPath(const CLI::App& command);
// The version line: "hyperservo 0.1.0 (commit 1a2b3c4d5e6f)".
std::string versionLine();

// Shared declarations.
CLI::Option* addProgressOption(CLI::App* command, std::string& mode);
// --threads: LibTorch's intra-op threads; 0 keeps its default (all cores).
CLI::Option* addThreadsOption(CLI::App* command, int& threads);
// A whole-number seed in [0, 2^62].
CLI::Option* addSeedOption(CLI::App* command, std::uint64_t& seed, const std::string& help);
// An InputError's message with its field named as this command's flag
// ("scene: ..." -> "--scene: ..."), where the command has that flag.
std::string messageNamingFlags(const CLI::App& command, const InputError& error);
// --scene NAME into `kind`, refusing a name that is not a scene kind (render/scene_kind.h).
CLI::Option* addSceneOption(CLI::App* command, SceneKind& kind, const std::string& help);
// A command that only holds others (train, calibrate, camera). Named alone,
// or with a word it does not hold, it says "EXPECTED, got \"WORD\"" (exit 2).
CLI::App* addCommandGroup(CommandLine& cli, const std::string& name, const std::string& description,
                          const std::string& expected);
// True when the user gave `name` on this command's line.
inline bool given(const CLI::App& command, const std::string& name) { return command.count(name) > 0; }

// The commands, each declaring itself into `cli`.
void declareEval(CommandLine& cli);
void declareTrain(CommandLine& cli);
void declareInfo(CommandLine& cli);
void declareBench(CommandLine& cli);
void declareGui(CommandLine& cli);
void declareRender(CommandLine& cli);
void declareDetect(CommandLine& cli);
void declareRobotCommands(CommandLine& cli);  // servo and emulate-ur
void declareCalibrate(CommandLine& cli);
void declareCamera(CommandLine& cli);
void declareMerge(CommandLine& cli);

}  // namespace hyperservo::cli
