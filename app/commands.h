#pragma once
// The headless subcommands of `hyperservo`. Each returns the process exit
// code: 0 done, 1 runtime failure, 2 bad input, 130 stopped by Ctrl-C.

namespace hyperservo::cli {

int runEval(int argc, char** argv);
int runTrain(int argc, char** argv);
int runInfo(int argc, char** argv);
int runBench(int argc, char** argv);
void printUsage();

}  // namespace hyperservo::cli
