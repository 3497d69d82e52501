#include "cli_options.hpp"

#include <cstdio>
#include <iostream>

#include "commands.hpp"
#include "quote.hpp"

namespace imufuse::tools {

std::optional<int> parse_options(int argc, char** argv, const std::string& synopsis,
                                 const po::options_description& desc, po::variables_map& vm,
                                 const po::positional_options_description* positional) {
  po::options_description all(desc);
  all.add_options()("help,h", "show this help and exit");
  try {
    po::command_line_parser parser(argc, argv);  // skips argv[0], the subcommand
    parser.options(all);
    // Without a positional description, a stray word is an error, not ignored.
    static const po::positional_options_description none;
    parser.positional(positional ? *positional : none);
    po::store(parser.run(), vm);
    if (vm.count("help")) {
      std::cout << "usage: " << synopsis << "\n\n" << all << "\n";
      return kExitOk;
    }
    po::notify(vm);
  } catch (const po::error& e) {
    // Boost repeats the offending argument as typed: escaped like any input.
    std::fprintf(stderr, "imufuse %s: %s (try 'imufuse %s --help')\n", argv[0],
                 codec::escaped(e.what(), std::string_view::npos).c_str(), argv[0]);
    return kExitUsage;
  }
  return std::nullopt;
}

int fail(const char* cmd, const std::string& message, int status) {
  std::fprintf(stderr, "imufuse %s: %s\n", cmd, message.c_str());
  return status;
}

}  // namespace imufuse::tools
