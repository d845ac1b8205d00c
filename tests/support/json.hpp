// A small JSON reader for test oracles: strings, arrays, objects, and numbers,
// true, false and null kept as their text. Throws std::runtime_error with the
// byte offset on malformed input.
#pragma once

#include <cctype>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace fmc::test {

struct Json {
  enum class Kind { kString, kArray, kObject, kLiteral } kind = Kind::kLiteral;
  std::string text;  // a string's value, or a literal's text
  std::vector<Json> array;
  std::map<std::string, Json> object;

  static Json string(std::string s) {
    Json j;
    j.kind = Kind::kString;
    j.text = std::move(s);
    return j;
  }
  static Json list(std::vector<Json> items) {
    Json j;
    j.kind = Kind::kArray;
    j.array = std::move(items);
    return j;
  }
  static Json dict(std::map<std::string, Json> items) {
    Json j;
    j.kind = Kind::kObject;
    j.object = std::move(items);
    return j;
  }
  const Json& operator[](const std::string& key) const {
    const auto it = object.find(key);
    if (it == object.end()) throw std::runtime_error("json: no key '" + key + "'");
    return it->second;
  }
  bool operator==(const Json& o) const {
    return kind == o.kind && text == o.text && array == o.array && object == o.object;
  }
  bool operator!=(const Json& o) const { return !(*this == o); }

  std::string dump() const {
    switch (kind) {
      case Kind::kString:
        return '"' + text + '"';
      case Kind::kLiteral:
        return text;
      case Kind::kArray: {
        std::string s = "[";
        for (std::size_t i = 0; i < array.size(); ++i) s += (i ? ", " : "") + array[i].dump();
        return s + "]";
      }
      case Kind::kObject: {
        std::string s = "{";
        bool first = true;
        for (const auto& [k, v] : object) {
          s += (first ? "\"" : ", \"") + k + "\": " + v.dump();
          first = false;
        }
        return s + "}";
      }
    }
    return {};
  }
};

class JsonParser {
 public:
  explicit JsonParser(const std::string& text) : s_(text) {}
  Json parse() {
    Json v = value();
    skip();
    if (at_ != s_.size()) fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("json: byte " + std::to_string(at_) + ": " + what);
  }
  void skip() {
    while (at_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[at_]))) ++at_;
  }
  char peek() {
    skip();
    if (at_ >= s_.size()) fail("unexpected end");
    return s_[at_];
  }
  void expect(char c) {
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++at_;
  }
  std::string string() {
    expect('"');
    std::string out;
    while (true) {
      if (at_ >= s_.size()) fail("unterminated string");
      const char c = s_[at_++];
      if (c == '"') return out;
      if (c != '\\') {
        out += c;
        continue;
      }
      if (at_ >= s_.size()) fail("unterminated escape");
      const char e = s_[at_++];
      switch (e) {
        case 'n':
          out += '\n';
          break;
        case 't':
          out += '\t';
          break;
        case 'r':
          out += '\r';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'u': {
          if (at_ + 4 > s_.size()) fail("short \\u escape");
          const unsigned code = std::stoul(s_.substr(at_, 4), nullptr, 16);
          at_ += 4;
          if (code < 0x80) {
            out += static_cast<char>(code);
          } else if (code < 0x800) {
            out += static_cast<char>(0xC0 | (code >> 6));
            out += static_cast<char>(0x80 | (code & 0x3F));
          } else {
            out += static_cast<char>(0xE0 | (code >> 12));
            out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
            out += static_cast<char>(0x80 | (code & 0x3F));
          }
          break;
        }
        default:
          out += e;
      }
    }
  }
  Json value() {
    const char c = peek();
    if (c == '"') return Json::string(string());
    if (c == '[') {
      ++at_;
      std::vector<Json> items;
      if (peek() == ']') {
        ++at_;
        return Json::list(std::move(items));
      }
      while (true) {
        items.push_back(value());
        if (peek() == ',') {
          ++at_;
          continue;
        }
        expect(']');
        return Json::list(std::move(items));
      }
    }
    if (c == '{') {
      ++at_;
      std::map<std::string, Json> items;
      if (peek() == '}') {
        ++at_;
        return Json::dict(std::move(items));
      }
      while (true) {
        if (peek() != '"') fail("expected a key");
        std::string key = string();
        expect(':');
        items[std::move(key)] = value();
        if (peek() == ',') {
          ++at_;
          continue;
        }
        expect('}');
        return Json::dict(std::move(items));
      }
    }
    const std::size_t start = at_;
    while (at_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[at_])) ||
                               s_[at_] == '-' || s_[at_] == '+' || s_[at_] == '.'))
      ++at_;
    if (at_ == start) fail("unexpected character");
    Json j;
    j.text = s_.substr(start, at_ - start);
    return j;
  }
  const std::string& s_;
  std::size_t at_ = 0;
};

inline Json parse_json(const std::string& text) { return JsonParser(text).parse(); }

}  // namespace fmc::test
