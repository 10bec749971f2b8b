// What every request must pass before a route sees it (the pre-routing hook of service.cc):
// the Host and Origin checks (DNS rebinding, cross-site requests), CORS for the allowed
// origins, the body's framing and type, and the bearer token. docs/server.md, "What is
// protected", says the same for users.
#include <arpa/inet.h>

#include <algorithm>
#include <cctype>

#include "rcnav/core/text.h"
#include "service_impl.h"

namespace rcnav::server {

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

// The name of a Host header ("[::1]:8080" -> "::1", "Example.org:80" -> "example.org").
std::string host_name(const std::string& host) {
  if (!host.empty() && host[0] == '[') {
    auto end = host.find(']');
    return end == std::string::npos ? host : host.substr(1, end - 1);
  }
  auto colon = host.rfind(':');
  if (colon != std::string::npos && host.find(':') == colon) return lower(host.substr(0, colon));
  return lower(host);
}

bool is_ip_literal(const std::string& name) {
  unsigned char buf[16];
  return inet_pton(AF_INET, name.c_str(), buf) == 1 || inet_pton(AF_INET6, name.c_str(), buf) == 1;
}

// A name that any page's DNS can point at this machine is not trusted (DNS rebinding): only IP
// literals, localhost and the names the operator listed are served.
bool host_allowed(const ServiceOptions& opt, const std::string& host) {
  if (host.empty()) return true;  // HTTP/1.0 without Host: no browser sends that
  std::string name = host_name(host);
  if (is_ip_literal(name) || name == "localhost") return true;
  for (const auto& h : opt.allow_hosts)
    if (lower(h) == name) return true;
  return false;
}

bool origin_allowed(const ServiceOptions& opt, const std::string& origin) {
  return std::find(opt.allow_origins.begin(), opt.allow_origins.end(), origin) != opt.allow_origins.end();
}

httplib::Server::HandlerResponse refuse(Response& res, int status, const std::string& code, const std::string& message,
                                        const std::string& field = "") {
  send_error(res, status, code, message, field);
  return httplib::Server::HandlerResponse::Handled;
}

}  // namespace

httplib::Server::HandlerResponse Service::Impl::guard(const Request& req, Response& res) {
  using HR = httplib::Server::HandlerResponse;
  res.set_header("Cache-Control", "no-store");
  res.set_header("X-Content-Type-Options", "nosniff");
  const std::string host = req.get_header_value("Host");
  if (!host_allowed(opt, host))
    return refuse(res, 403, "forbidden",
                  "the Host '" + printable(host, 100) +
                      "' is not an address of this server (start it with --allow-host NAME to serve that name)",
                  "Host");
  // a page of another origin: only when the operator allowed it (then with CORS headers)
  const std::string origin = req.get_header_value("Origin");
  const bool same_origin =
      origin.empty() || lower(origin) == "http://" + lower(host) || lower(origin) == "https://" + lower(host);
  if (!same_origin) {
    if (!origin_allowed(opt, origin))
      return refuse(res, 403, "forbidden",
                    "requests from the origin '" + printable(origin, 100) +
                        "' are not allowed (start the server with --allow-origin ORIGIN to allow that page)",
                    "Origin");
    res.set_header("Access-Control-Allow-Origin", origin);
    res.set_header("Vary", "Origin");
    res.set_header("Access-Control-Expose-Headers", "Location, Retry-After");
  }
  if (req.method == "OPTIONS") {  // a CORS pre-flight (or a plain OPTIONS)
    res.status = 204;
    res.set_header("Allow", "GET, POST, DELETE, OPTIONS");
    if (!same_origin) {
      res.set_header("Access-Control-Allow-Methods", "GET, POST, DELETE");
      res.set_header("Access-Control-Allow-Headers", "Content-Type, Authorization");
      res.set_header("Access-Control-Max-Age", "600");
    }
    return HR::Handled;
  }
  // the body: framed (no read until the client closes), within the limit, and JSON (a form or
  // text/plain POST is what a foreign page can send without asking the browser first)
  const std::string length = req.get_header_value("Content-Length");
  const bool chunked = lower(req.get_header_value("Transfer-Encoding")).find("chunked") != std::string::npos;
  if (!length.empty() && !chunked) {
    if (length.size() > 19 || length.find_first_not_of("0123456789") != std::string::npos) {
      res.set_header("Connection", "close");
      return refuse(res, 400, "bad_request", "Content-Length is not a number", "Content-Length");
    }
    const std::size_t cap = body_limit(req);
    if (std::stoull(length) > cap) {
      res.set_header("Connection", "close");
      return refuse(res, 413, "payload_too_large", "the body exceeds the limit of " + std::to_string(cap) + " bytes", "body");
    }
  }
  if ((req.method == "POST" || req.method == "PUT" || req.method == "PATCH") && length.empty() && !chunked) {
    res.set_header("Connection", "close");
    return refuse(res, 411, "length_required", "a body needs a Content-Length header (or chunked transfer encoding)",
                  "Content-Length");
  }
  const bool has_body = chunked || length.find_first_not_of('0') != std::string::npos;
  if (has_body) {
    std::string type = lower(req.get_header_value("Content-Type"));
    type = type.substr(0, type.find(';'));
    type.erase(std::remove(type.begin(), type.end(), ' '), type.end());
    // a dataset file: any type a browser form or a foreign page cannot send without asking first
    // (text/plain and the form types are what a cross-site request can send); else JSON
    const bool upload = is_dataset_upload(req);
    const bool refused = upload ? (type == "text/plain" || type == "application/x-www-form-urlencoded" ||
                                   type == "multipart/form-data" || type.empty())
                                : type != "application/json";
    if (refused) {
      res.set_header("Connection", "close");
      const std::string got = "(got '" + printable(req.get_header_value("Content-Type"), 100) + "'; with curl: ";
      return refuse(res, 415, "unsupported_media_type",
                    upload ? "send a dataset file as 'Content-Type: text/csv' or 'application/octet-stream' " + got +
                                 "--data-binary @FILE -H 'Content-Type: application/octet-stream')"
                           : "the body must be sent as 'Content-Type: application/json' " + got +
                                 "-H 'Content-Type: application/json' or --json)",
                    "Content-Type");
    }
  }
  bool protected_route = req.path.rfind("/v1/", 0) == 0 || req.path == "/v1" || req.path == "/metrics";
  if (!opt.token.empty() && protected_route) {
    std::string h = req.get_header_value("Authorization");
    if (h.rfind("Bearer ", 0) != 0 || !constant_time_equal(h.substr(7), opt.token)) {
      res.set_header("WWW-Authenticate", "Bearer");
      return refuse(res, 401, "unauthorized", "a valid 'Authorization: Bearer <token>' header is required");
    }
  }
  return HR::Unhandled;
}

}  // namespace rcnav::server
