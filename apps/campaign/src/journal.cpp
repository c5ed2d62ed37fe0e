// The journal: "kestrel-campaign\t<header>\n", then "<index>\t<row>\n" per finished run in the
// order the rows arrived. Written by rank 0 only, one flushed line at a time.
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "dispatcher.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::campaign {

namespace detail {

std::string journal_header(const Task& task) { return "kestrel-campaign\t" + task.header; }

}  // namespace detail

namespace {

// "123" -> 123; -1 for anything else (sign, spaces, empty, overflow).
std::int64_t parse_index(const std::string& text) {
  if (text.empty() || text.size() > 18) return -1;
  std::int64_t value = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return -1;
    value = value * 10 + (c - '0');
  }
  return value;
}

}  // namespace

std::vector<std::string> read_journal(const std::filesystem::path& journal, const Task& task) {
  std::ifstream in(journal, std::ios::binary);
  if (!in) throw std::runtime_error(journal.string() + ": cannot open the journal");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  const std::string name = "--resume: " + journal.string();

  std::vector<std::string> rows(static_cast<std::size_t>(task.runs));
  std::size_t begin = 0;
  int line = 0;
  while (begin < text.size()) {
    const std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) break;  // the last line was cut off mid-write: run it again
    const std::string content = text.substr(begin, end - begin);
    begin = end + 1;
    ++line;
    if (line == 1) {
      if (content != detail::journal_header(task))
        throw InvalidInput(name +
                           ": written by another campaign (other options or input); remove it "
                           "or run without --resume");
      continue;
    }
    const std::size_t tab = content.find('\t');
    const std::int64_t index = tab == std::string::npos ? -1 : parse_index(content.substr(0, tab));
    if (index < 0 || index >= task.runs || tab + 1 == content.size())
      throw InvalidInput(name + " line " + std::to_string(line) + ": expected '<run index below " +
                         std::to_string(task.runs) + "><TAB><row>'");
    std::string& row = rows[static_cast<std::size_t>(index)];
    if (!row.empty()) continue;  // a run written twice keeps its first row
    row = content.substr(tab + 1);
    if (task.check_row) {
      try {
        task.check_row(index, row);
      } catch (const std::exception& error) {
        throw InvalidInput(name + " line " + std::to_string(line) + ": not a row this campaign "
                           "writes (" + error.what() + "); remove the journal or run without --resume");
      }
    }
  }
  if (line == 0) throw InvalidInput(name + ": empty journal (no header line)");
  return rows;
}

std::vector<std::int64_t> parse_indices(const std::string& text, const char* option,
                                        std::int64_t runs) {
  std::vector<std::int64_t> indices;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    const std::int64_t index = parse_index(item);
    if (index < 0 || index >= runs)
      throw InvalidInput(std::string(option) + ": expected comma-separated run indices in [0, " +
                         std::to_string(runs) + "), got \"" + text + "\"");
    indices.push_back(index);
  }
  return indices;
}

}  // namespace kestrel::campaign
