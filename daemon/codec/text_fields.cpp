#include "text_fields.hpp"

#include <charconv>
#include <cmath>

namespace imufuse::codec {

std::vector<std::string_view> split_fields(std::string_view text, char separator) {
  std::vector<std::string_view> fields;
  while (true) {
    const std::size_t p = text.find(separator);
    fields.push_back(text.substr(0, p));
    if (p == std::string_view::npos) return fields;
    text.remove_prefix(p + 1);
  }
}

bool parse_finite(std::string_view field, double& out) {
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), out);
  return !field.empty() && ec == std::errc() && end == field.data() + field.size() && std::isfinite(out);
}

}  // namespace imufuse::codec
