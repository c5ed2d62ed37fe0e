#include "kestrel/io/json_fields.hpp"

#include <algorithm>
#include <cctype>
#include <string>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::io {
namespace {

std::string lowercase(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Optimal-string-alignment distance of a and b is at most one.
bool within_one_edit(const std::string& a, const std::string& b) {
  if (a == b) return true;
  const std::size_t la = a.size(), lb = b.size();
  if (la == lb) {
    std::size_t first = 0;
    while (a[first] == b[first]) ++first;
    if (a.compare(first + 1, std::string::npos, b, first + 1, std::string::npos) == 0)
      return true;  // one substitution
    return first + 1 < la && a[first] == b[first + 1] && a[first + 1] == b[first] &&
           a.compare(first + 2, std::string::npos, b, first + 2, std::string::npos) == 0;
  }
  if (la + 1 != lb && lb + 1 != la) return false;
  const std::string& shorter = la < lb ? a : b;
  const std::string& longer = la < lb ? b : a;
  std::size_t first = 0;
  while (first < shorter.size() && shorter[first] == longer[first]) ++first;
  return shorter.compare(first, std::string::npos, longer, first + 1, std::string::npos) == 0;
}

}  // namespace

void reject_near_miss_fields(const nlohmann::json& object,
                             std::initializer_list<std::string_view> known,
                             std::string_view prefix) {
  if (!object.is_object()) return;
  for (const auto& item : object.items()) {
    const std::string& key = item.key();
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    const std::string lower = lowercase(key);
    for (std::string_view name : known) {
      const std::string lower_name = lowercase(name);
      if (lower == lower_name || (name.size() >= 2 && within_one_edit(lower, lower_name)))
        throw InvalidInput(std::string(prefix) + key + ": unknown field; did you mean \"" +
                           std::string(name) + "\"?");
    }
  }
}

}  // namespace kestrel::io
