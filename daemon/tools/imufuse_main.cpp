#include <cstdio>
#include <cstring>
#include <exception>
#include <string_view>

#include "commands.hpp"
#include "quote.hpp"

namespace {

void usage(std::FILE* f) {
  std::fprintf(f, "usage: imufuse COMMAND [OPTIONS]\n\ncommands:\n");
  for (const auto& c : imufuse::tools::commands())
    std::fprintf(f, "  %-10.*s %.*s\n", static_cast<int>(c.name.size()), c.name.data(),
                 static_cast<int>(c.summary.size()), c.summary.data());
  std::fprintf(f,
               "\noptions:\n"
               "  -h, --help  show this help and exit\n"
               "  --version   print the version and exit\n"
               "\n'imufuse COMMAND --help' describes a command's options.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return imufuse::tools::kExitUsage;
  }
  std::string_view name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  if (name == "--version") {
    std::printf("imufuse %s\n", IMUFUSE_VERSION);
    return 0;
  }
  for (const auto& c : imufuse::tools::commands()) {
    if (c.name == name) {
      try {
        return c.run(argc - 1, argv + 1);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "imufuse %s: %s\n", argv[1], e.what());
        return imufuse::tools::kExitSoftware;
      }
    }
  }
  std::fprintf(stderr, "imufuse: unknown command %s (try 'imufuse --help')\n",
               imufuse::codec::quote(name).c_str());
  return imufuse::tools::kExitUsage;
}
