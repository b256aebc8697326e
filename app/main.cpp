// `hyperservo`: the workbench's command line. Every command runs headless;
// with no command the workbench opens.

#include "command_line.h"

#include "util/allocator.h"

int main(int argc, char** argv) {
  hyperservo::keepFreedMemoryInTheHeap();
  hyperservo::cli::CommandLine cli;
  return cli.run(argc, argv);
}
