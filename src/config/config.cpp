#include "config/config.hpp"

#include <toml++/toml.h>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/errors.hpp"

namespace statlin {

struct Config::Impl {
  toml::table table;
  std::string source;
};

namespace {

// Refuses, before toml++ sees it, TOML text that toml++ 3.3 does not survive:
// a non-ASCII character outside a string or comment (never valid TOML; toml++
// reaches an "unreachable" branch, undefined behaviour, on some of them, and
// on those of unreachable_for_tomlpp in strings too), a
// table header whose first character cannot start a key (`[ = 1`) and a '}'
// where an array expects a value (`[1, }`; each an assertion that fails in
// toml++), and arrays or inline tables nested deeper than kMaxNesting (its
// recursion).
constexpr int kMaxNesting = 32;

// The code points toml++ 3.3's is_non_ascii_horizontal_whitespace does not
// cover (its lookup table falls through to "unreachable"). toml++ may test a
// character for whitespace wherever it is not in a comment, so these are
// refused everywhere but in comments.
bool unreachable_for_tomlpp(char32_t c) {
  return (c > 0xA0 && c <= 0x499) || (c >= 0x2C5E && c <= 0x3057 && c != 0x3000) ||
         (c >= 0xFB26 && c < 0xFEFF);
}

// The code point of the UTF-8 sequence at text[i] (0 when it is not one).
char32_t code_point_at(const std::string& text, std::size_t i) {
  const auto b = [&](std::size_t k) {
    return k < text.size() ? static_cast<unsigned char>(text[k]) : 0u;
  };
  const unsigned lead = b(i);
  if (lead >= 0xC0 && lead < 0xE0) return ((lead & 0x1Fu) << 6) | (b(i + 1) & 0x3Fu);
  if (lead >= 0xE0 && lead < 0xF0)
    return ((lead & 0x0Fu) << 12) | ((b(i + 1) & 0x3Fu) << 6) | (b(i + 2) & 0x3Fu);
  return 0;
}

void check_parsable(const std::string& text, const std::string& source) {
  int line = 1;
  std::string open;  // the brackets open here: '[' (array or header) or '{'
  const auto refuse = [&](const std::string& why) {
    throw InputError(source + ":" + std::to_string(line) + ": invalid TOML: " + why);
  };
  const std::size_t n = text.size();
  const auto at = [&](std::size_t i) { return i < n ? text[i] : '\0'; };
  const auto blank = [](char c) { return c == ' ' || c == '\t'; };
  const auto starts_key = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '"' ||
           c == '\'' || c == ']';
  };
  bool line_start = true;  // only blanks so far on this line
  for (std::size_t i = 0; i < n; ++i) {
    const char c = text[i];
    const bool header = line_start && open.empty() && c == '[';
    if (c != '\n' && !blank(c)) line_start = false;
    if (c == '\n') {
      ++line;
      line_start = true;
    } else if (header) {
      std::size_t k = i + 1;
      while (blank(at(k))) ++k;
      if (at(k) == '[') ++k;
      while (blank(at(k))) ++k;
      if (k < n && !starts_key(at(k))) refuse("a table header must start with a key");
    } else if (c == '#') {
      while (i + 1 < n && text[i + 1] != '\n') ++i;
    } else if (c == '"' || c == '\'') {
      const bool multi = at(i + 1) == c && at(i + 2) == c;
      const bool escapes = c == '"';
      i += multi ? 3 : 1;
      for (; i < n; ++i) {
        if (text[i] == '\n') {
          ++line;
          if (!multi) break;  // an unterminated string: toml++ says so
        } else if (unreachable_for_tomlpp(code_point_at(text, i))) {
          refuse("a character that toml++ cannot read here (only comments may hold it)");
        } else if (escapes && text[i] == '\\') {
          // The escaped character, when ASCII (toml++ tests the one after a
          // backslash for whitespace: a non-ASCII one is checked above next).
          if (at(i + 1) == '\n') ++line;
          if (static_cast<unsigned char>(at(i + 1)) < 0x80) ++i;
        } else if (text[i] == c && (!multi || (at(i + 1) == c && at(i + 2) == c))) {
          if (multi) {
            i += 2;
            for (int extra = 0; extra < 2 && at(i + 1) == c; ++extra) ++i;
          }
          break;
        }
      }
    } else if (c == '[' || c == '{') {
      open += c;
      if (static_cast<int>(open.size()) > kMaxNesting)
        refuse("arrays or tables nested deeper than " + std::to_string(kMaxNesting));
    } else if (c == '}' && !open.empty() && open.back() == '[') {
      refuse("'}' in an array");
    } else if ((c == ']' || c == '}') && !open.empty()) {
      open.pop_back();
    } else if (static_cast<unsigned char>(c) >= 0x80) {
      refuse("a non-ASCII character outside a string or comment");
    }
  }
}

toml::table parse_or_throw(const std::string& text, const std::string& source) {
  check_parsable(text, source);
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream msg;
    msg << source << ":" << e.source().begin.line << ": invalid TOML: " << e.description();
    throw InputError(msg.str());
  }
}

bool is_numeric(const toml::node& n) {
  return n.is_integer() || n.is_floating_point();
}

bool same_kind(const toml::node& a, const toml::node& b) {
  if (is_numeric(a) && is_numeric(b)) return true;
  if (a.is_array() && b.is_array()) {
    const auto& aa = *a.as_array();
    const auto& bb = *b.as_array();
    // An empty default array accepts numbers; otherwise elements must match in kind.
    for (const auto& x : bb)
      if (aa.empty() ? !is_numeric(x) : !same_kind(aa[0], x)) return false;
    return true;
  }
  return a.type() == b.type();
}

std::string kind_name(const toml::node& n) {
  if (is_numeric(n)) return "a number";
  if (n.is_string()) return "a string";
  if (n.is_boolean()) return "a boolean";
  if (n.is_array()) return "an array";
  return "a table";
}

}  // namespace

Config::Config(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Config::Config(const Config& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
Config& Config::operator=(const Config& o) {
  impl_ = std::make_unique<Impl>(*o.impl_);
  return *this;
}
Config::Config(Config&&) noexcept = default;
Config& Config::operator=(Config&&) noexcept = default;
Config::~Config() = default;

Config Config::from_toml(const std::string& defaults, const std::string& source) {
  auto impl = std::make_unique<Impl>();
  impl->table = parse_or_throw(defaults, source);
  impl->source = source;
  return Config(std::move(impl));
}

void Config::merge_toml(const std::string& text, const std::string& source) {
  const toml::table user = parse_or_throw(text, source);
  // Validate everything first so that a bad file changes nothing.
  for (const auto& [key, node] : user) {
    const std::string k(key.str());
    const toml::node* def = impl_->table.get(k);
    if (def == nullptr) throw InputError(source + ": unknown config key '" + k + "'");
    if (!same_kind(*def, node))
      throw InputError(source + ": config key '" + k + "' must be " + kind_name(*def));
    if (k == "problem" && node.value<std::string>() != def->value<std::string>())
      throw InputError(source + ": config key 'problem' cannot change the problem ('" +
                       def->value<std::string>().value_or("") + "')");
  }
  for (const auto& [key, node] : user) impl_->table.insert_or_assign(key, node);
}

void Config::merge_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read config file");
  std::stringstream buf;
  buf << in.rdbuf();
  merge_toml(buf.str(), path);
}

void Config::apply_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("--set '" + assignment + "': expected key=value");
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  const std::string source = "--set " + key;
  std::string text = key + " = " + value;
  // A bare word (e.g. `--set dispersion=diagonal`) is taken as a string.
  try {
    check_parsable(text, source);
    (void)toml::parse(text);
  } catch (const std::exception&) {  // InputError or toml::parse_error
    text = key + " = \"" + value + "\"";
  }
  merge_toml(text, source);
}

bool Config::has(const std::string& key) const {
  return impl_->table.get(key) != nullptr;
}

namespace {
const toml::node& find(const toml::table& t, const std::string& key, const std::string& source) {
  const toml::node* n = t.get(key);
  if (n == nullptr) throw InputError(source + ": missing config key '" + key + "'");
  return *n;
}
}  // namespace

double Config::number(const std::string& key) const {
  const auto& n = find(impl_->table, key, impl_->source);
  if (auto v = n.value<double>(); v && is_numeric(n)) return *v;
  throw InputError("config key '" + key + "' must be a number");
}

long Config::integer(const std::string& key) const {
  const auto& n = find(impl_->table, key, impl_->source);
  if (auto v = n.value<int64_t>(); v && n.is_integer()) return static_cast<long>(*v);
  throw InputError("config key '" + key + "' must be an integer");
}

bool Config::boolean(const std::string& key) const {
  const auto& n = find(impl_->table, key, impl_->source);
  if (auto v = n.value<bool>()) return *v;
  throw InputError("config key '" + key + "' must be true or false");
}

std::string Config::string(const std::string& key) const {
  const auto& n = find(impl_->table, key, impl_->source);
  if (auto v = n.value<std::string>()) return *v;
  throw InputError("config key '" + key + "' must be a string");
}

std::vector<double> Config::vector(const std::string& key, int size) const {
  const auto& n = find(impl_->table, key, impl_->source);
  const toml::array* arr = n.as_array();
  if (arr == nullptr) throw InputError("config key '" + key + "' must be an array of numbers");
  std::vector<double> out;
  for (const auto& x : *arr) {
    if (!is_numeric(x)) throw InputError("config key '" + key + "' must be an array of numbers");
    out.push_back(*x.value<double>());
  }
  if (size >= 0 && static_cast<int>(out.size()) != size)
    throw InputError("config key '" + key + "' must have " + std::to_string(size) +
                     " entries, got " + std::to_string(out.size()));
  return out;
}

std::vector<std::string> Config::keys() const {
  std::vector<std::string> k;
  for (const auto& [key, node] : impl_->table) k.emplace_back(key.str());
  return k;
}

nlohmann::json Config::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [key, node] : impl_->table) {
    const std::string k(key.str());
    if (node.is_integer())
      j[k] = *node.value<int64_t>();
    else if (node.is_floating_point())
      j[k] = *node.value<double>();
    else if (node.is_boolean())
      j[k] = *node.value<bool>();
    else if (node.is_string())
      j[k] = *node.value<std::string>();
    else if (node.is_array()) {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& x : *node.as_array()) {
        if (is_numeric(x))
          a.push_back(*x.value<double>());
        else if (x.is_string())
          a.push_back(*x.value<std::string>());
      }
      j[k] = a;
    }
  }
  return j;
}

namespace {

// The TOML writer of Config::to_toml, for the values a config holds: every
// double exactly (the fewest significant digits that read back to it, always
// with a '.' or an exponent so that it reads back as a float; inf and nan as
// TOML spells them), strings with TOML's escapes (non-ASCII too: the text is
// ASCII), arrays and inline tables;
// one `key = value` line per key, in the table's (sorted) order. The fuzz
// harness tests/fuzz/fuzz_config.cpp checks that it reads back to the same
// values.
void write_toml_string(std::ostream& out, const std::string& text) {
  out << '"';
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x80) {
      // Non-ASCII as an escape (the text is UTF-8: toml++ checked it), so
      // that the output is ASCII, which check_parsable always lets through.
      const int extra = u >= 0xF0 ? 3 : u >= 0xE0 ? 2 : 1;
      char32_t cp = u & (0x3Fu >> extra);
      for (int k = 1; k <= extra && i + 1 < text.size(); ++k)
        cp = (cp << 6) | (static_cast<unsigned char>(text[++i]) & 0x3Fu);
      char buf[16];
      if (cp > 0xFFFF)
        std::snprintf(buf, sizeof buf, "\\U%08x", static_cast<unsigned>(cp));
      else
        std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(cp));
      out << buf;
      continue;
    }
    switch (c) {
      case '"':
        out << "\\\"";
        break;
      case '\\':
        out << "\\\\";
        break;
      case '\n':
        out << "\\n";
        break;
      case '\t':
        out << "\\t";
        break;
      case '\r':
        out << "\\r";
        break;
      default:
        if (u < 0x20 || u == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", u);
          out << buf;
        } else {
          out << c;
        }
    }
  }
  out << '"';
}

void write_toml_key(std::ostream& out, const std::string& key) {
  const bool bare = !key.empty() && std::all_of(key.begin(), key.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
  if (bare)
    out << key;
  else
    write_toml_string(out, key);
}

void write_toml_double(std::ostream& out, double v) {
  if (std::isnan(v)) {
    out << (std::signbit(v) ? "-nan" : "nan");
    return;
  }
  if (std::isinf(v)) {
    out << (v < 0 ? "-inf" : "inf");
    return;
  }
  // The shortest of 15 to 17 significant digits that reads back to v.
  char buf[40];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  std::string text(buf);
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  out << text;
}

void write_toml_value(std::ostream& out, const toml::node& node) {
  if (node.is_integer()) {
    out << *node.value<int64_t>();
  } else if (node.is_floating_point()) {
    write_toml_double(out, *node.value<double>());
  } else if (node.is_boolean()) {
    out << (*node.value<bool>() ? "true" : "false");
  } else if (node.is_string()) {
    write_toml_string(out, *node.value<std::string>());
  } else if (const toml::array* a = node.as_array()) {
    out << '[';
    for (std::size_t i = 0; i < a->size(); ++i) {
      if (i > 0) out << ", ";
      write_toml_value(out, (*a)[i]);
    }
    out << ']';
  } else if (const toml::table* t = node.as_table()) {
    out << '{';
    bool first = true;
    for (const auto& [key, value] : *t) {
      out << (first ? " " : ", ");
      first = false;
      write_toml_key(out, std::string(key.str()));
      out << " = ";
      write_toml_value(out, value);
    }
    out << (first ? "}" : " }");
  } else {
    // Dates and times: only where a problem's own defaults put them (a user's
    // value must keep the default's kind), and toml++ writes them exactly.
    node.visit([&](const auto& v) { out << v; });
  }
}

}  // namespace

std::string Config::to_toml() const {
  std::ostringstream out;
  for (const auto& [key, node] : impl_->table) {
    write_toml_key(out, std::string(key.str()));
    out << " = ";
    write_toml_value(out, node);
    out << '\n';
  }
  return out.str();
}

std::vector<std::string> tagged_keys(const std::string& toml_text, const std::string& tag) {
  auto is_word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  std::vector<std::string> keys;
  std::istringstream in(toml_text);
  std::string line;
  while (std::getline(in, line)) {
    // The comment starts at the first '#' outside a string.
    std::size_t hash = std::string::npos;
    char quote = 0;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quote != 0) {
        if (c == '\\' && quote == '"')
          ++i;
        else if (c == quote)
          quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '#') {
        hash = i;
        break;
      }
    }
    const std::size_t eq = line.find('=');
    if (hash == std::string::npos || eq == std::string::npos || eq > hash) continue;
    const std::size_t start = line.find_first_not_of(" \t#", hash);
    if (start == std::string::npos || line.compare(start, tag.size(), tag) != 0) continue;
    if (start + tag.size() < line.size() && is_word(line[start + tag.size()])) continue;
    const std::size_t k0 = line.find_first_not_of(" \t");
    std::size_t k1 = eq;
    while (k1 > k0 && (line[k1 - 1] == ' ' || line[k1 - 1] == '\t')) --k1;
    if (k0 >= k1) continue;
    keys.push_back(line.substr(k0, k1 - k0));
  }
  return keys;
}

}  // namespace statlin
