// The web page: the files of --web-dir (and the plotting library), confined to that folder.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "service_impl.h"

namespace rcnav::server {

namespace fs = std::filesystem;

namespace {

std::string mime_type(const fs::path& p) {
  std::string e = p.extension().string();
  if (e == ".html") return "text/html; charset=utf-8";
  if (e == ".js" || e == ".mjs") return "text/javascript; charset=utf-8";
  if (e == ".css") return "text/css; charset=utf-8";
  if (e == ".json") return "application/json";
  if (e == ".svg") return "image/svg+xml";
  if (e == ".png") return "image/png";
  if (e == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

// The installed plotting library's version (node_modules/plotly.js-dist-min/package.json), ""
// when it cannot be read: the versioned URL vendor/plotly-<version>.min.js names exactly that
// file, so browsers may keep it for good (a new version is a new URL)
std::string plotly_version(const fs::path& root) {
  std::ifstream in(root / "node_modules" / "plotly.js-dist-min" / "package.json");
  if (!in) return "";
  const Json j = Json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("version") || !j["version"].is_string()) return "";
  const std::string v = j["version"].get<std::string>();
  const bool plain = !v.empty() && v.size() <= 32 &&
                     std::all_of(v.begin(), v.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-'; });
  return plain ? v : "";
}

}  // namespace

void serve_static(const std::string& web_dir, const Request& req, Response& res) {
  if (web_dir.empty()) throw Error(ErrorCode::kNotFound, "path", "no web page configured (--web-dir)");
  std::string rel = req.matches.size() > 1 ? std::string(req.matches[1]) : std::string();
  if (rel.empty()) rel = "index.html";
  std::error_code ec;  // a path the file system refuses (too long, ...) is a missing file
  fs::path root = fs::weakly_canonical(web_dir, ec);
  if (ec) throw Error(ErrorCode::kNotFound, "path", "no web page folder");
  fs::path file;
  bool immutable = false;  // the versioned plotting library: cacheable for a year
  const fs::path plotly = root / "node_modules" / "plotly.js-dist-min" / "plotly.min.js";
  if (rel == "vendor/plotly.min.js") {
    file = plotly;
  } else if (rel.rfind("vendor/plotly-", 0) == 0) {  // only the installed version's name
    const std::string v = plotly_version(root);
    if (v.empty() || rel != "vendor/plotly-" + v + ".min.js") throw Error(ErrorCode::kNotFound, "path", "no such file");
    file = plotly;
    immutable = true;
  } else {
    fs::path r(rel);
    for (const auto& part : r)
      if (part == ".." || part == "." || part.string().empty() || part.string()[0] == '.')
        throw Error(ErrorCode::kNotFound, "path", "no such file");
    std::string first = r.begin()->string();
    if (first == "node_modules" || first == "test" || first == "package.json" || first == "package-lock.json")
      throw Error(ErrorCode::kNotFound, "path", "no such file");
    file = fs::weakly_canonical(root / r, ec);
    if (ec) throw Error(ErrorCode::kNotFound, "path", "no such file");
    // the resolved file must stay inside the web folder (symlinks included)
    auto [m, _] = std::mismatch(root.begin(), root.end(), file.begin(), file.end());
    if (m != root.end()) throw Error(ErrorCode::kNotFound, "path", "no such file");
  }
  if (!fs::is_regular_file(file, ec)) throw Error(ErrorCode::kNotFound, "path", "no such file");
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  res.status = 200;
  res.set_header("X-Content-Type-Options", "nosniff");
  if (immutable) {  // every other answer keeps the guard's no-store
    res.headers.erase("Cache-Control");
    res.set_header("Cache-Control", "public, max-age=31536000, immutable");
  }
  std::string type = mime_type(file);
  // large scripts (plotly.min.js): a JavaScript type that cpp-httplib does not brotli-compress
  // on every request (seconds for 5 MB at its fixed highest quality)
  if (type.rfind("text/javascript", 0) == 0 && ss.str().size() > (512u << 10)) type = "application/x-javascript";
  res.set_content(ss.str(), type.c_str());
}

}  // namespace rcnav::server
