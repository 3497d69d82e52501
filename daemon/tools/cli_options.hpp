// Shared option handling for the subcommands: --help, unknown options and
// bad values all end the same way (help on stdout / one line on stderr).
#pragma once

#include <boost/program_options.hpp>
#include <optional>
#include <string>

namespace imufuse::tools {

namespace po = boost::program_options;

// Parses argv (argv[0] = subcommand) against `desc`, with `positional` if any.
// Returns an exit status when the command should stop now (help printed: 0;
// error printed: kExitUsage), nullopt to go on. `synopsis` heads the help text.
// `hidden` holds options parsed but not listed in --help (the one that takes
// the positional words, which the synopsis describes). With positional words,
// a word that is a negative number (`set gyro-bandwidth -1`) is one of them,
// not an option.
std::optional<int> parse_options(int argc, char** argv, const std::string& synopsis,
                                 const po::options_description& desc, po::variables_map& vm,
                                 const po::positional_options_description* positional = nullptr,
                                 const po::options_description* hidden = nullptr);

// Prints "imufuse CMD: message" on stderr and returns `status`.
int fail(const char* cmd, const std::string& message, int status);

}  // namespace imufuse::tools
