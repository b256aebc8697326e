#pragma once
// A small, strict command-line parser: every flag is declared, an unknown
// flag or a malformed value is an InputError that names the flag.
//
//   CliArgs args(argc - 2, argv + 2);
//   std::string object = args.value("--object", "apriltag");
//   int trials = args.integer("--trials", 500, 1, 1000000);
//   args.finish();  // rejects anything not read

#include <map>
#include <set>
#include <string>
#include <vector>

namespace hyperservo::cli {

class CliArgs {
 public:
  CliArgs(int argc, char** argv);

  bool flag(const std::string& name);  // a flag without a value
  std::string value(const std::string& name, const std::string& fallback);
  std::string required(const std::string& name);
  double number(const std::string& name, double fallback, double min, double max);
  long long integer(const std::string& name, long long fallback, long long min, long long max);
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  // Throws for flags given but never asked for (typos, flags of another command).
  void finish() const;

 private:
  std::map<std::string, std::string> values_;
  std::set<std::string> bare_;  // flags given without a value
  std::set<std::string> asked_;
};

}  // namespace hyperservo::cli
