#include "cli_options.hpp"

#include <cctype>
#include <charconv>
#include <cstdio>
#include <iostream>
#include <vector>

#include "commands.hpp"
#include "quote.hpp"

namespace imufuse::tools {

namespace {

// Claims a word like -1 or -0.5e-3 as a positional value: no subcommand has
// an option spelled with a digit or a dot.
std::vector<po::option> negative_number(std::vector<std::string>& args) {
  const std::string& a = args.front();
  if (a.size() < 2 || a[0] != '-' || !(std::isdigit(static_cast<unsigned char>(a[1])) || a[1] == '.')) return {};
  double v = 0;
  const auto [p, ec] = std::from_chars(a.data() + 1, a.data() + a.size(), v);
  if (ec != std::errc() || p != a.data() + a.size()) return {};
  po::option o;  // an empty key: the positional description names it
  o.value.push_back(a);
  o.original_tokens.push_back(a);
  args.erase(args.begin());
  return {o};
}

}  // namespace

std::optional<int> parse_options(int argc, char** argv, const std::string& synopsis,
                                 const po::options_description& desc, po::variables_map& vm,
                                 const po::positional_options_description* positional,
                                 const po::options_description* hidden) {
  po::options_description shown(desc);
  shown.add_options()("help,h", "show this help and exit");
  po::options_description all(shown);
  if (hidden) all.add(*hidden);
  try {
    po::command_line_parser parser(argc, argv);  // skips argv[0], the subcommand
    parser.options(all);
    // Without a positional description, a stray word is an error, not ignored.
    static const po::positional_options_description none;
    parser.positional(positional ? *positional : none);
    if (positional) parser.extra_style_parser(negative_number);
    po::store(parser.run(), vm);
    if (vm.count("help")) {
      std::cout << "usage: " << synopsis << "\n\n" << shown << "\n";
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
