#include "data/mot.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "data/io.h"

namespace mocap {
namespace {

std::string Trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t' || s[a] == '\r')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\r')) --b;
  return s.substr(a, b - a);
}

std::vector<std::string> Cells(const std::string& line) {
  std::vector<std::string> cells;
  const bool tabs = line.find('\t') != std::string::npos;
  if (tabs) {
    std::string cur;
    for (char ch : line) {
      if (ch == '\t') {
        cells.push_back(Trim(cur));
        cur.clear();
      } else {
        cur += ch;
      }
    }
    cells.push_back(Trim(cur));
    // Leading/trailing tabs around numbers (OpenSim pads with spaces, not tabs).
    while (!cells.empty() && cells.back().empty()) cells.pop_back();
  } else {
    std::istringstream in(line);
    std::string c;
    while (in >> c) cells.push_back(c);
  }
  return cells;
}

}  // namespace

int MotTable::Find(const std::string& column) const {
  for (size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == column) return static_cast<int>(i);
  return -1;
}

Status ParseMot(const std::string& name, const std::string& text, MotTable* table) {
  *table = MotTable();
  std::vector<std::string> lines;
  {
    size_t start = 0;
    while (start <= text.size()) {
      size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      std::string l = text.substr(start, end - start);
      if (!l.empty() && l.back() == '\r') l.pop_back();
      lines.push_back(std::move(l));
      start = end + 1;
    }
  }
  size_t i = 0;
  long n_rows = -1, n_columns = -1;
  bool ended = false;
  for (; i < lines.size(); ++i) {
    const std::string l = Trim(lines[i]);
    if (i == 0) table->name = l;
    if (l == "endheader") {
      ended = true;
      ++i;
      break;
    }
    const size_t eq = l.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = Trim(l.substr(0, eq)), value = Trim(l.substr(eq + 1));
    if (key == "nRows") n_rows = std::strtol(value.c_str(), nullptr, 10);
    if (key == "nColumns") n_columns = std::strtol(value.c_str(), nullptr, 10);
    if (key == "inDegrees") table->in_degrees = value == "yes" || value == "true";
  }
  if (!ended) return FileError(name, "", "no 'endheader' line (not an OpenSim .mot/.sto)");
  while (i < lines.size() && Trim(lines[i]).empty()) ++i;
  if (i >= lines.size()) return FileError(name, "line " + std::to_string(i + 1), "no column names after endheader");
  std::vector<std::string> head = Cells(lines[i]);
  if (head.empty() || head[0] != "time")
    return FileError(name, "line " + std::to_string(i + 1),
                     "first column is '" + (head.empty() ? "" : head[0]) + "', not 'time'");
  if (n_columns >= 0 && static_cast<size_t>(n_columns) != head.size())
    return FileError(name, "line " + std::to_string(i + 1),
                     "nColumns=" + std::to_string(n_columns) + " but " + std::to_string(head.size()) + " columns");
  table->columns.assign(head.begin() + 1, head.end());
  const size_t nc = head.size();
  for (++i; i < lines.size(); ++i) {
    if (Trim(lines[i]).empty()) continue;
    const std::vector<std::string> cells = Cells(lines[i]);
    const std::string where = "line " + std::to_string(i + 1);
    if (cells.size() != nc)
      return FileError(name, where, std::to_string(cells.size()) + " cells, expected " + std::to_string(nc));
    for (size_t c = 0; c < nc; ++c) {
      char* end = nullptr;
      const double v = std::strtod(cells[c].c_str(), &end);
      if (end == cells[c].c_str() || *end != '\0') return FileError(name, where, "'" + cells[c] + "' is not a number");
      if (!std::isfinite(v)) return FileError(name, where, "non-finite value in column '" + head[c] + "'");
      if (c == 0) {
        if (!table->times.empty() && v < table->times.back()) return FileError(name, where, "time decreases");
        table->times.push_back(v);
      } else {
        table->values.push_back(v);
      }
    }
  }
  if (n_rows >= 0 && static_cast<size_t>(n_rows) != table->times.size())
    return FileError(name, "",
                     "nRows=" + std::to_string(n_rows) + " but " + std::to_string(table->times.size()) + " rows");
  return Status::Ok();
}

Status ReadMot(const std::string& path, MotTable* table) {
  std::string text;
  MOCAP_RETURN_IF_ERROR(ReadFileText(path, &text, uint64_t{1} << 30));
  return ParseMot(path, text, table);
}

std::string SerializeMot(const MotTable& t) {
  std::string out;
  out += t.name + "\nversion=1\nnRows=" + std::to_string(t.times.size()) +
         "\nnColumns=" + std::to_string(t.columns.size() + 1) + "\ninDegrees=" + (t.in_degrees ? "yes" : "no") + "\n\n";
  out += "Units are S.I. units (second, meters, Newtons, ...)\n";
  if (t.in_degrees) out += "Angles are in degrees.\n";
  out += "\nendheader\ntime";
  for (const auto& c : t.columns) out += "\t" + c;
  out += "\n";
  char buf[64];
  for (size_t r = 0; r < t.times.size(); ++r) {
    std::snprintf(buf, sizeof buf, "%16.8f", t.times[r]);
    out += buf;
    for (size_t c = 0; c < t.columns.size(); ++c) {
      std::snprintf(buf, sizeof buf, "\t%16.8f", t.values[r * t.columns.size() + c]);
      out += buf;
    }
    out += "\n";
  }
  return out;
}

Status WriteMot(const std::string& path, const MotTable& t) {
  if (t.values.size() != t.times.size() * t.columns.size())
    return FileError(path, "", "table values do not match rows x columns");
  for (const auto& c : t.columns)
    if (c.empty() || c.find_first_of("\t\n\r ") != std::string::npos)
      return FileError(path, "", "column name '" + c + "' is empty or holds whitespace");
  for (double v : t.values)
    if (!std::isfinite(v)) return FileError(path, "", "non-finite value");
  return WriteFileAtomic(path, SerializeMot(t));
}

}  // namespace mocap
