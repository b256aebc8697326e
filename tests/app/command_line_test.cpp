// `hyperservo --help` at every level, `--version`, parse errors, and
// docs/cli.md, all against the parser's own declarations.
#include "command_line.h"
#include "cli_runner.h"
#include "util/build_info.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace hyperservo {
namespace {

using hyperservo::cli_test::CommandResult;
using hyperservo::cli_test::expectRefused;
using hyperservo::cli_test::hyperservo;
using hyperservo::cli_test::readFile;

// "hyperservo train controller" -> "train controller"
std::string wordsAfterProgram(const CLI::App& command) {
  const std::string path = cli::commandPath(command);
  return path.substr(path.find(' ') + 1);
}

TEST(CommandLine, EveryCommandsHelpListsEveryFlagItAcceptsWithItsDefault) {
  cli::CommandLine commandLine;
  const std::vector<const CLI::App*> commands = commandLine.leafCommands();
  ASSERT_GE(commands.size(), 14u);  // eval ... gui, with train's and calibrate's three and two
  for (const CLI::App* command : commands) {
    const std::string words = wordsAfterProgram(*command);
    const CommandResult r = hyperservo(words + " --help");
    ASSERT_EQ(r.exitCode, 0) << words << ": " << r.err;
    EXPECT_NE(r.out.find("Usage: hyperservo " + words), std::string::npos) << r.out;
    int flags = 0;
    for (const CLI::Option* option : command->get_options()) {
      // Every way to spell the option: --name, or a positional's name.
      const std::string name = option->get_lnames().empty() ? option->get_name() : "--" + option->get_lnames().front();
      EXPECT_NE(r.out.find(name), std::string::npos) << words << " --help does not list " << name;
      const std::string shown = option->get_default_str();
      if (!shown.empty()) {
        EXPECT_NE(r.out.find(name), std::string::npos);
        EXPECT_NE(r.out.find("=" + shown), std::string::npos)
            << words << " --help: " << name << " without its default " << shown;
      }
      ++flags;
    }
    EXPECT_GE(flags, 2) << words;  // --help and at least one of its own
  }
}

TEST(CommandLine, TheTopLevelHelpNamesEveryCommand) {
  const CommandResult r = hyperservo("--help");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* command : {"eval", "train", "info", "bench", "render", "merge", "detect", "servo", "emulate-ur",
                              "calibrate", "camera", "gui"}) {
    EXPECT_NE(r.out.find(std::string("\n  ") + command + " "), std::string::npos) << command << " missing from\n"
                                                                                  << r.out;
  }
  EXPECT_EQ(hyperservo("help").out, r.out);
  EXPECT_NE(hyperservo("train --help").out.find("controller"), std::string::npos);
}

TEST(CommandLine, VersionNamesTheVersionAndTheCommit) {
  const CommandResult r = hyperservo("--version");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(r.out.rfind("hyperservo " + std::string(projectVersion()) + " (commit ", 0), 0u) << r.out;
  EXPECT_NE(std::string(sourceCommit()), "");
}

TEST(CommandLine, ParseErrorsExitTwoAndNameTheFlag) {
  expectRefused({{"eval --trials 0 --out /tmp/x", "--trials"},
                 {"eval --trials 2 --trials 3 --out /tmp/x", "--trials"},
                 {"eval --lambda fast --out /tmp/x", "--lambda"},
                 {"render --scene mars --out /tmp/x", "--scene"},
                 {"train observer --backbone vgg --dataset a.json --out /tmp/x", "--backbone"},
                 {"servo --robot sim --rate 0", "--rate"},
                 {"eval --out /tmp/x --frobnicate 3", "--frobnicate: unknown option for this command"},
                 {"train controller --out", "--out"}});
}

TEST(CommandLine, DocsCliMdIsTheParsersReference) {
  const std::string file = std::string(HYPERSERVO_SOURCE_DIR) + "/docs/cli.md";
  const std::string expected = cli::CommandLine().markdownReference();
  EXPECT_EQ(readFile(file), expected) << file
                                      << " is out of date: run `build/app/hyperservo cli-reference > docs/cli.md`";
  EXPECT_EQ(hyperservo("cli-reference").out, expected);
}

}  // namespace
}  // namespace hyperservo
