#include "signloc/platform/perceptron_file.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace signloc::platform {

unsigned long long fnv1a64(const std::string& bytes) {
  unsigned long long h = 1469598103934665603ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string formatPerceptron(const Perceptron& p, const std::string& comment) {
  std::string body = "signloc-perceptron 1\n";
  std::istringstream cs(comment);
  for (std::string line; std::getline(cs, line);) body += "# " + line + "\n";
  char buf[64];
  body += "dim 128\n";
  std::snprintf(buf, sizeof buf, "bias %.9g\n", static_cast<double>(p.bias));
  body += buf;
  body += "weights";
  for (float w : p.weights) {
    std::snprintf(buf, sizeof buf, " %.9g", static_cast<double>(w));
    body += buf;
  }
  body += "\n";
  std::snprintf(buf, sizeof buf, "checksum %016llx\n", fnv1a64(body));
  return body + buf;
}

bool writePerceptronFile(const std::string& path, const Perceptron& p, const std::string& comment,
                         std::string& error) {
  std::ofstream out(path, std::ios::binary);
  const std::string text = formatPerceptron(p, comment);
  out << text;
  if (!out) {
    error = path + ": cannot write weights file";
    return false;
  }
  return true;
}

namespace {
bool parseFloat(const std::string& tok, float& out) {
  char* end = nullptr;
  const double v = std::strtod(tok.c_str(), &end);
  if (tok.empty() || end != tok.c_str() + tok.size() || !std::isfinite(v)) return false;
  out = static_cast<float>(v);
  return true;
}
}  // namespace

PerceptronResult parsePerceptron(const std::string& text, const std::string& name) {
  PerceptronResult r;
  auto fail = [&](const std::string& why) {
    r.ok = false;
    r.error = name + ": " + why;
    return r;
  };
  if (text.empty()) return fail("empty weights file");
  const std::size_t cpos = text.rfind("checksum ");
  if (cpos == std::string::npos || (cpos != 0 && text[cpos - 1] != '\n'))
    return fail("no checksum line (truncated file?)");
  const std::string body = text.substr(0, cpos);
  std::string ctok = text.substr(cpos + 9);
  while (!ctok.empty() && (ctok.back() == '\n' || ctok.back() == '\r' || ctok.back() == ' '))
    ctok.pop_back();
  char expect[32];
  std::snprintf(expect, sizeof expect, "%016llx", fnv1a64(body));
  if (ctok.size() != 16) return fail("malformed checksum line");
  if (ctok != expect) return fail("checksum mismatch (file corrupt or edited)");
  std::istringstream in(body);
  std::string line;
  if (!std::getline(in, line) || line != "signloc-perceptron 1")
    return fail(
        "not a signloc perceptron file, or unsupported version (expected "
        "'signloc-perceptron 1' on the first line)");
  bool have_dim = false, have_bias = false, have_weights = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "dim") {
      std::string v;
      ls >> v;
      if (v != "128") return fail("dim must be 128");
      have_dim = true;
    } else if (key == "bias") {
      std::string v;
      ls >> v;
      if (!parseFloat(v, r.perceptron.bias)) return fail("bias is not a finite number");
      have_bias = true;
    } else if (key == "weights") {
      std::size_t n = 0;
      for (std::string v; ls >> v; ++n) {
        if (n >= Perceptron::kDim) return fail("more than 128 weights");
        if (!parseFloat(v, r.perceptron.weights[n]))
          return fail("weight " + std::to_string(n) + " is not a finite number");
      }
      if (n != Perceptron::kDim) return fail("expected 128 weights, found " + std::to_string(n));
      have_weights = true;
    } else {
      return fail("unknown line '" + key + "'");
    }
  }
  if (!have_dim || !have_bias || !have_weights) return fail("missing dim, bias or weights line");
  r.ok = true;
  return r;
}

PerceptronResult readPerceptronFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    PerceptronResult r;
    r.error = path + ": cannot open weights file";
    return r;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parsePerceptron(ss.str(), path);
}

}  // namespace signloc::platform
