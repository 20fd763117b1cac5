#include "json.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "common.hpp"

namespace covprop::cli {

std::string JsonEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size() + 8);
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  size_t i = 0;
  while (i < n) {
    const unsigned char c = s[i];
    if (c < 0x80) {
      switch (c) {
        case '"': out += "\\\""; break;
        case '\\': out += "\\\\"; break;
        case '\b': out += "\\b"; break;
        case '\f': out += "\\f"; break;
        case '\n': out += "\\n"; break;
        case '\r': out += "\\r"; break;
        case '\t': out += "\\t"; break;
        default:
          if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out += buf;
          } else {
            out.push_back(static_cast<char>(c));
          }
      }
      ++i;
      continue;
    }
    // Multi-byte UTF-8: copy a well-formed sequence, replace anything else by U+FFFD.
    size_t len = 0;
    unsigned int cp = 0;
    if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
      cp = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      cp = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      cp = c & 0x07;
    }
    bool ok = len > 0 && i + len <= n;
    for (size_t k = 1; ok && k < len; ++k) {
      if ((s[i + k] & 0xC0) != 0x80) ok = false;
      cp = (cp << 6) | (s[i + k] & 0x3F);
    }
    // Reject overlong forms, surrogates and code points above U+10FFFF.
    if (ok && ((len == 3 && cp < 0x800) || (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)) ||
               (cp >= 0xD800 && cp <= 0xDFFF)))
      ok = false;
    if (ok) {
      out.append(text, i, len);
      i += len;
    } else {
      out += "\xEF\xBF\xBD";
      ++i;
    }
  }
  return out;
}

std::string JsonObject::Number(double value) {
  return std::isfinite(value) ? FormatDouble17(value) : std::string("null");
}

JsonObject& JsonObject::Add(const std::string& key, double value) {
  return AddRaw(key, Number(value));
}

JsonObject& JsonObject::Add(const std::string& key, int value) {
  return AddRaw(key, std::to_string(value));
}

JsonObject& JsonObject::Add(const std::string& key, long long value) {
  return AddRaw(key, std::to_string(value));
}

JsonObject& JsonObject::Add(const std::string& key, bool value) {
  return AddRaw(key, value ? "true" : "false");
}

namespace {

// Built by appending: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string&&.
std::string Quoted(const std::string& text) {
  std::string out(1, '"');
  out.append(JsonEscape(text));
  out.push_back('"');
  return out;
}

}  // namespace

JsonObject& JsonObject::Add(const std::string& key, const std::string& value) {
  return AddRaw(key, Quoted(value));
}

JsonObject& JsonObject::Add(const std::string& key, const char* value) {
  return Add(key, std::string(value ? value : ""));
}

JsonObject& JsonObject::Add(const std::string& key, const std::vector<std::string>& values) {
  std::string json = "[";
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) json += ", ";
    json += Quoted(values[i]);
  }
  json += "]";
  return AddRaw(key, json);
}

JsonObject& JsonObject::AddNull(const std::string& key) { return AddRaw(key, "null"); }

JsonObject& JsonObject::AddRaw(const std::string& key, const std::string& json) {
  members_.emplace_back(key, json);
  return *this;
}

std::string JsonObject::Str() const {
  std::string out = "{";
  for (size_t i = 0; i < members_.size(); ++i) {
    out += i ? ",\n  " : "\n  ";
    out += Quoted(members_[i].first);
    out += ": ";
    out += members_[i].second;
  }
  out += members_.empty() ? "}\n" : "\n}\n";
  return out;
}

std::string JsonNumberArray(const std::vector<double>& values) {
  std::string json = "[";
  for (size_t k = 0; k < values.size(); ++k)
    json += (k ? ", " : "") + JsonObject::Number(values[k]);
  return json + "]";
}

std::string JsonComplexArray(const std::vector<std::complex<double>>& values) {
  std::string json = "[";
  for (size_t k = 0; k < values.size(); ++k)
    json += std::string(k ? ", " : "") + "[" + JsonObject::Number(values[k].real()) + ", " +
            JsonObject::Number(values[k].imag()) + "]";
  return json + "]";
}

std::string JsonStringArray(const std::vector<std::string>& values) {
  std::string json = "[";
  for (size_t i = 0; i < values.size(); ++i)
    json += (i ? ", \"" : "\"") + JsonEscape(values[i]) + "\"";
  return json + "]";
}

}  // namespace covprop::cli
