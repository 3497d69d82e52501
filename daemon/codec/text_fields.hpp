// The small pieces of option syntax that several grammars share
// ("IDX:KIND@T", "constant:DEG_S:AXIS"): fields split on one separator, and a
// field that must be one finite number, all of it.
#pragma once

#include <string_view>
#include <vector>

namespace imufuse::codec {

// "a:b::c" -> {"a", "b", "", "c"}; "" -> {""}.
std::vector<std::string_view> split_fields(std::string_view text, char separator);

// The whole field is one finite number (a leading '+' allowed).
bool parse_finite(std::string_view field, double& out);

}  // namespace imufuse::codec
