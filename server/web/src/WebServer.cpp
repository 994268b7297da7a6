/// @brief WebServer: a guarded router over HttpsServer, the page's files and the control API.
#include "lightbox/web/WebServer.h"

#include "lightbox/display/DisplayModel.h"
#include "lightbox/display/Scene.h"
#include "lightbox/web/Errors.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <functional>
#include <map>
#include <optional>
#include <regex>

namespace lightbox::web {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kCookie = "lb_session";
// Ids in URLs: a letter or digit first, so that "." and ".." never reach the backend.
constexpr const char* kId = "([A-Za-z0-9][A-Za-z0-9._-]{0,127})";

std::string oneLine(std::string s) {
    std::replace(s.begin(), s.end(), '\n', ' ');
    std::replace(s.begin(), s.end(), '\r', ' ');
    if (s.size() > 300) s = s.substr(0, 300) + "...";
    return s;
}

void sendJson(HttpResponse& res, int status, const json& body) {
    res.status = status;
    res.setHeader("Cache-Control", "no-store");
    res.setContent(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void sendError(HttpResponse& res, int status, const std::string& message) {
    sendJson(res, status, {{"error", oneLine(message)}});
}

std::string cookieValue(const HttpRequest& req, const std::string& name) {
    const std::string header = req.header("Cookie");
    std::size_t pos = 0;
    while (pos < header.size()) {
        std::size_t end = header.find(';', pos);
        if (end == std::string::npos) end = header.size();
        std::string item = header.substr(pos, end - pos);
        item.erase(0, item.find_first_not_of(' '));
        if (item.size() > name.size() && item.compare(0, name.size(), name) == 0 &&
            item[name.size()] == '=')
            return item.substr(name.size() + 1);
        pos = end + 1;
    }
    return {};
}

std::string sessionCookie(const std::string& id, std::chrono::seconds maxAge) {
    return std::string(kCookie) + "=" + id + "; Path=/; Max-Age=" + std::to_string(maxAge.count()) +
           "; Secure; HttpOnly; SameSite=Strict";
}

const std::string& stringField(const json& body, const char* key) {
    if (!body.is_object() || !body.contains(key) || !body[key].is_string())
        throw BadRequestError(std::string("body needs a string field \"") + key + "\"");
    return body[key].get_ref<const std::string&>();
}

// The GL renderer takes 8 clip planes and a light-field display's depth range uses 2 of them.
constexpr std::size_t kMaxSceneClipPlanes = 6;
// Every epoch's scene goes to every node; an editor needs far fewer points than this.
constexpr std::size_t kMaxTransferFunctionPoints = 1024;

bool isId(const std::string& s) {
    static const std::regex re(kId);
    return std::regex_match(s, re);
}

// DICOM UIDs: digits and dots, at most 64 characters (PS3.5 9.1).
bool isUid(const std::string& s) {
    static const std::regex re("[0-9]+(\\.[0-9]+)*");
    return !s.empty() && s.size() <= 64 && std::regex_match(s, re);
}

/// A PACS query value, checked before it becomes a C-FIND key. Messages name the field, never
/// the value (it may be a patient's name).
void checkPacsValue(const std::string& key, const std::string& v) {
    const std::string field = "PACS query field \"" + key + "\"";
    if (v.size() > 64) throw BadRequestError(field + " is longer than 64 characters");
    for (unsigned char ch : v)
        if (ch < 0x20 || ch == 0x7f || ch == '\\')
            throw BadRequestError(field + " contains a control character or backslash");
    static const std::regex date("([0-9]{8})?(-([0-9]{8})?)?");
    static const std::regex modality("[A-Z0-9_]{1,16}");
    if (key == "study_date" && (v.empty() || v == "-" || !std::regex_match(v, date)))
        throw BadRequestError(field + " must be YYYYMMDD or a range YYYYMMDD-YYYYMMDD");
    if (key == "modality" && !std::regex_match(v, modality))
        throw BadRequestError(field + " must be a DICOM modality such as CT or MR");
    if (key == "study_uid" && !isUid(v))
        throw BadRequestError(field + " must be a DICOM UID (digits and dots)");
}

bool changesState(const std::string& method) {
    return method == "POST" || method == "PUT" || method == "DELETE" || method == "PATCH";
}

}  // namespace

fs::path resolveIngestFolder(const std::string& requested, const std::vector<fs::path>& roots) {
    if (requested.empty()) throw BadRequestError("empty folder path");
    if (requested.find('\0') != std::string::npos)
        throw BadRequestError("folder path contains a NUL byte");
    if (roots.empty())
        throw BadRequestError("folder ingest is not enabled (no ingest roots configured)");
    fs::path p(requested);
    for (const auto& part : p)
        if (part == "..") throw BadRequestError("folder path must not contain '..'");
    if (p.is_relative()) p = roots.front() / p;
    std::error_code ec;
    fs::path real = fs::canonical(p, ec);
    if (ec || !fs::is_directory(real, ec))
        throw BadRequestError("no such folder under the ingest roots");
    for (const auto& root : roots) {
        fs::path realRoot = fs::canonical(root, ec);
        if (ec) continue;
        auto [r, f] = std::mismatch(realRoot.begin(), realRoot.end(), real.begin(), real.end());
        if (r == realRoot.end()) return real;
    }
    throw BadRequestError("folder is outside the allowed ingest roots");
}

enum class Access { Public, User, Admin };

/// One API request being served: its session and body, and what the audit line records.
struct Call {
    const HttpRequest& req;
    HttpResponse& res;
    std::optional<Session> session;
    json body;
    json audit = json::object();
    std::vector<std::string> matches;
    const std::string& user() const { return session->account.name; }
};

/// The page's files by extension; module scripts need a JavaScript type under nosniff.
std::string contentTypeOf(const fs::path& file) {
    static const std::map<std::string, std::string> types{
        {".html", "text/html"},       {".js", "text/javascript"},  {".mjs", "text/javascript"},
        {".css", "text/css"},         {".json", "application/json"}, {".png", "image/png"},
        {".jpg", "image/jpeg"},       {".svg", "image/svg+xml"},   {".ico", "image/x-icon"},
        {".txt", "text/plain"}};
    auto it = types.find(file.extension().string());
    return it == types.end() ? "application/octet-stream" : it->second;
}

struct WebServer::Impl {
    WebServer& owner;
    ControlBackend& backend;
    LoginThrottle throttle;
    fs::path pageDir;
    using Handler = std::function<void(Call&)>;
    struct Route {
        std::string method;
        std::regex pattern;
        std::function<void(HttpRequest&, HttpResponse&)> handler;
    };
    std::vector<Route> routes;
    HttpsServer server;

    Impl(WebServer& o, ControlBackend& b, const WebConfig& c)
        : owner(o),
          backend(b),
          throttle(c.loginThrottle),
          pageDir(c.pageDir),
          server(c.certFile, c.keyFile, c.limits,
                 [this](HttpRequest& req, HttpResponse& res) { handle(req, res); }) {}

    /// Every request: the security headers, then the first route whose method and pattern
    /// match, else the page's files, else 404.
    void handle(HttpRequest& req, HttpResponse& res) {
        res.setHeader("X-Content-Type-Options", "nosniff");
        res.setHeader("X-Frame-Options", "DENY");
        res.setHeader("Referrer-Policy", "no-referrer");
        res.setHeader("Strict-Transport-Security", "max-age=31536000");
        res.setHeader("Content-Security-Policy",
                      "default-src 'self'; img-src 'self' blob: data:; frame-ancestors 'none'");
        for (const auto& r : routes) {
            std::smatch m;
            if (r.method != req.method || !std::regex_match(req.path, m, r.pattern)) continue;
            for (const auto& part : m) req.matches.push_back(part.str());
            return r.handler(req, res);
        }
        if (req.method == "GET" && req.path.rfind("/api/", 0) != 0 && servePageFile(req, res))
            return;
        if (req.path.rfind("/api/", 0) == 0) return sendError(res, 404, "no such resource");
        res.status = 404;
        res.setContent("no such resource\n", "text/plain");
    }

    /// A file of the page folder (no "..", no hidden files); false when there is none.
    bool servePageFile(const HttpRequest& req, HttpResponse& res) {
        if (pageDir.empty()) return false;
        std::string rel = req.path.substr(1);
        if (rel.empty() || rel.back() == '/') rel += "index.html";
        fs::path file = pageDir;
        std::istringstream parts(rel);
        for (std::string part; std::getline(parts, part, '/');) {
            if (part.empty() || part[0] == '.' || part.find('\\') != std::string::npos)
                return false;
            file /= part;
        }
        std::error_code ec;
        if (!fs::is_regular_file(file, ec)) return false;
        std::ifstream in(file, std::ios::binary);
        std::ostringstream content;
        content << in.rdbuf();
        if (!in) return false;
        res.status = 200;
        res.setContent(content.str(), contentTypeOf(file));
        return true;
    }

    /// Registers a route: session, CSRF and role checks first, then the handler; backend
    /// exceptions become JSON errors; `action` non-empty: an audit line with the outcome.
    void route(const std::string& method, const std::string& pattern, Access access,
               const std::string& action, Handler handler) {
        routes.push_back({method, std::regex(pattern),
                          [this, method, access, action, handler](HttpRequest& req,
                                                                  HttpResponse& res) {
                              serve(method, access, action, handler, req, res);
                          }});
    }

    void serve(const std::string& method, Access access, const std::string& action,
               const Handler& handler, const HttpRequest& req, HttpResponse& res) {
        Call call{req, res, std::nullopt, json(), json::object(), {}};
        call.matches = req.matches;
        if (access != Access::Public) {
            call.session = owner.sessions_->touch(cookieValue(req, kCookie));
            if (!call.session) return sendError(res, 401, "not logged in or session expired");
            if (changesState(method) &&
                !SessionStore::csrfMatches(*call.session, req.header("X-CSRF-Token")))
                return sendError(res, 403, "missing or wrong X-CSRF-Token header");
            if (access == Access::Admin && call.session->account.role != Role::Admin) {
                if (!action.empty())
                    owner.audit_->record(call.user(), action, "refused: not admin");
                return sendError(res, 403, "this action needs an admin account");
            }
        }
        int status = 200;
        try {
            if (method == "POST" && !req.body.empty()) {
                const std::string type = req.header("Content-Type");
                if (type.rfind("application/json", 0) != 0)
                    throw BadRequestError("request body must be application/json");
                call.body = json::parse(req.body);
            } else if (method == "POST") {
                call.body = json::object();
            }
        } catch (const json::exception& e) {  // syntax, or a number beyond double
            status = 400;
            sendError(res, 400, std::string("malformed JSON body: ") + e.what());
        } catch (const BadRequestError& e) {
            status = 415;
            sendError(res, 415, e.what());
        }
        if (status == 200) {
            try {
                handler(call);
                status = res.status;
            } catch (const NotFoundError& e) {
                status = 404;
                sendError(res, 404, e.what());
            } catch (const BadRequestError& e) {
                status = 400;
                sendError(res, 400, e.what());
            } catch (const display::ConfigError& e) {
                status = 400;
                sendError(res, 400, e.what());
            } catch (const WebError& e) {
                status = 400;
                sendError(res, 400, e.what());
            } catch (const ConflictError& e) {
                status = 409;
                sendError(res, 409, e.what());
            } catch (const json::exception& e) {
                status = 400;
                sendError(res, 400, std::string("bad request body: ") + e.what());
            } catch (const std::exception& e) {
                status = 500;
                spdlog::error("web: {} {}: {}", method, req.path, oneLine(e.what()));
                sendError(res, 500, "internal error (see the server log)");
            }
        }
        if (!action.empty() && call.session && status == 429)
            owner.audit_->recordCoalesced(action + " throttled " + call.user() + " " +
                                              req.remoteAddress,
                                          call.user(), action, "refused: throttled", call.audit);
        else if (!action.empty() && call.session)
            owner.audit_->record(call.user(), action,
                                 status < 300 ? "ok" : "error " + std::to_string(status),
                                 call.audit);
    }

    /// 429 with Retry-After for a throttled attempt.
    static void sendThrottled(HttpResponse& res, std::chrono::milliseconds wait) {
        const long seconds = std::max<long>(1, static_cast<long>((wait.count() + 999) / 1000));
        res.setHeader("Retry-After", std::to_string(seconds));
        sendError(res, 429,
                  "too many failed attempts; try again in " + std::to_string(seconds) + " s");
    }

    // The throttle's key for a typed name: bounded, since it is whatever the client sent.
    static std::string nameKey(const std::string& name) { return name.substr(0, 128); }

    void login(const HttpRequest& req, HttpResponse& res) {
        const std::string& address = req.remoteAddress;
        json body;
        try {
            if (req.header("Content-Type").rfind("application/json", 0) != 0)
                return sendError(res, 415, "request body must be application/json");
            body = json::parse(req.body);
            stringField(body, "name");
            stringField(body, "password");
        } catch (const json::exception& e) {  // syntax, or a number beyond double
            return sendError(res, 400, std::string("malformed JSON body: ") + e.what());
        } catch (const BadRequestError& e) {
            return sendError(res, 400, e.what());
        }
        const std::string name = body["name"];
        // Counted before the slow check, so parallel guesses cannot outrun the limit.
        if (auto wait = throttle.begin(address, nameKey(name))) {
            // One line per address and interval, with a count: a flood cannot fill the disk.
            owner.audit_->recordCoalesced("login throttled " + address, "", "login",
                                          "refused: throttled", {{"address", address}});
            return sendThrottled(res, *wait);
        }
        auto account = owner.accounts_->verify(name, body["password"]);
        if (!account) {
            // The typed name is not recorded: users type passwords into it by mistake.
            owner.audit_->record("", "login", "refused: wrong name or password",
                                 {{"address", address}});
            return sendError(res, 401, "wrong name or password");
        }
        throttle.succeeded(address, nameKey(name));
        Session s = owner.sessions_->create(*account);
        owner.audit_->record(account->name, "login", "ok", {{"address", address}});
        res.setHeader("Set-Cookie",
                       sessionCookie(s.id, owner.sessions_->config().absoluteTimeout));
        sendJson(
            res, 200,
            {{"name", account->name}, {"role", roleName(account->role)}, {"csrf", s.csrfToken}});
    }

    void registerRoutes(const WebConfig& config) {
        routes.push_back({"POST", std::regex("/api/login"),
                          [this](HttpRequest& req, HttpResponse& res) { login(req, res); }});
        route("POST", "/api/logout", Access::User, "logout", [this](Call& c) {
            owner.sessions_->remove(c.session->id);
            c.res.setHeader("Set-Cookie", std::string(kCookie) +
                                               "=; Path=/; Max-Age=0; Secure; HttpOnly; "
                                               "SameSite=Strict");
            sendJson(c.res, 200, {{"ok", true}});
        });
        route("GET", "/api/me", Access::User, "", [](Call& c) {
            sendJson(c.res, 200,
                     {{"name", c.user()},
                      {"role", roleName(c.session->account.role)},
                      {"csrf", c.session->csrfToken}});
        });
        route("POST", "/api/me/password", Access::User, "account.password", [this](Call& c) {
            const std::string& old = stringField(c.body, "old");
            const std::string& next = stringField(c.body, "new");
            // The same throttle as logins: a stolen session must not become a password oracle.
            if (auto wait = throttle.begin(c.req.remoteAddress, nameKey(c.user())))
                return sendThrottled(c.res, *wait);
            if (!owner.accounts_->verify(c.user(), old))
                throw BadRequestError("the current password is wrong");
            throttle.succeeded(c.req.remoteAddress, nameKey(c.user()));
            owner.accounts_->setPassword(c.user(), next);
            owner.sessions_->removeAccount(c.user());
            sendJson(c.res, 200, {{"ok", true}});
        });

        // Catalog and scene: every logged-in account.
        route("GET", "/api/datasets", Access::User, "", [this](Call& c) {
            sendJson(c.res, 200, {{"datasets", backend.listDatasets()}});
        });
        route("GET", std::string("/api/datasets/") + kId, Access::User, "", [this](Call& c) {
            // Patient and study info: for logged-in accounts only, which every caller here is.
            sendJson(c.res, 200, backend.datasetInfo(c.matches[1], true));
        });
        route("GET", std::string("/api/datasets/") + kId + "/histogram", Access::User, "",
              [this](Call& c) { sendJson(c.res, 200, backend.histogram(c.matches[1])); });
        route("GET", "/api/presets", Access::User, "", [this](Call& c) {
            sendJson(c.res, 200, {{"presets", backend.presets()}});
        });
        route("POST", "/api/scene", Access::User, "", [this](Call& c) {
            const std::string& dataset = stringField(c.body, "dataset");
            if (!isId(dataset)) throw BadRequestError("\"dataset\" is not a dataset id");
            if (!c.body.contains("scene") || !c.body["scene"].is_object())
                throw BadRequestError("body needs an object field \"scene\"");
            const display::Scene parsed =
                display::parseScene(c.body["scene"], "scene");  // throws ConfigError: 400
            if (parsed.clipPlanes.size() > kMaxSceneClipPlanes)
                throw BadRequestError(
                    "scene: clip_planes has " + std::to_string(parsed.clipPlanes.size()) +
                    " planes, at most " + std::to_string(kMaxSceneClipPlanes) + " are rendered");
            if (parsed.transferFunction.points.size() > kMaxTransferFunctionPoints)
                throw BadRequestError("scene: transfer_function.points has more than " +
                                      std::to_string(kMaxTransferFunctionPoints) + " points");
            auto epoch = backend.submitScene(dataset, c.body["scene"]);
            sendJson(c.res, 200, {{"epoch", epoch}});
        });
        route("GET", "/api/epoch", Access::User, "", [this](Call& c) {
            sendJson(c.res, 200, {{"epoch", backend.currentEpoch()}});
        });
        route("GET", "/api/input", Access::User, "", [this](Call& c) {
            sendJson(c.res, 200, backend.inputStatus());
        });
        route(
            "GET", std::string("/api/preview/") + kId + "\\.jpg", Access::User, "",
            [this](Call& c) {
                auto jpeg = backend.previewJpeg(c.matches[1]);
                if (!jpeg || !jpeg->bytes || jpeg->bytes->empty())
                    throw NotFoundError("no image composed yet for output '" + c.matches[1] + "'");
                c.res.status = 200;
                c.res.setHeader("Cache-Control", "no-store");
                // The page compares it with the epoch it sent to know when a change shows.
                c.res.setHeader("X-Lightbox-Epoch", std::to_string(jpeg->epoch));
                const auto& b = *jpeg->bytes;
                c.res.setContent(std::string(reinterpret_cast<const char*>(b.data()), b.size()),
                                 "image/jpeg");
            });
        route("GET", "/api/outputs", Access::User, "", [this](Call& c) {
            json list = backend.outputs();
            if (list.is_object() && list.contains("outputs")) list = list["outputs"];
            if (!list.is_array()) throw std::runtime_error("backend outputs() is not a list");
            sendJson(c.res, 200, {{"outputs", list}});
        });
        route("GET", "/api/scene", Access::User, "",
              [this](Call& c) { sendJson(c.res, 200, backend.sceneState()); });

        // Administration.
        route("GET", "/api/nodes", Access::Admin, "", [this](Call& c) {
            sendJson(c.res, 200, {{"nodes", backend.nodeTable()}});
        });
        route("POST", std::string("/api/nodes/") + kId + "/drain", Access::Admin, "node.drain",
              [this](Call& c) {
                  c.audit["node"] = c.matches[1];
                  backend.drainNode(c.matches[1]);
                  sendJson(c.res, 200, {{"ok", true}});
              });
        route("DELETE", std::string("/api/nodes/") + kId, Access::Admin, "node.remove",
              [this](Call& c) {
                  c.audit["node"] = c.matches[1];
                  backend.removeNode(c.matches[1]);
                  sendJson(c.res, 200, {{"ok", true}});
              });
        route("DELETE", std::string("/api/datasets/") + kId, Access::Admin, "dataset.delete",
              [this](Call& c) {
                  c.audit["dataset"] = c.matches[1];
                  backend.deleteDataset(c.matches[1]);
                  sendJson(c.res, 200, {{"ok", true}});
              });
        route("POST", std::string("/api/datasets/") + kId + "/verify", Access::Admin,
              "dataset.verify", [this](Call& c) {
                  c.audit["dataset"] = c.matches[1];
                  json result = backend.verifyDataset(c.matches[1]);
                  if (result.is_object() && result.contains("ok"))
                      c.audit["verified"] = result["ok"];
                  sendJson(c.res, 200, result);
              });
        const auto roots = config.ingestRoots;
        route("POST", "/api/ingest/folder", Access::Admin, "ingest.folder", [this, roots](Call& c) {
            // The folder's name may carry a patient's name: the audit has the job only.
            fs::path folder = resolveIngestFolder(stringField(c.body, "path"), roots);
            std::string job = backend.startFolderIngest(folder);
            c.audit["job"] = job;
            sendJson(c.res, 202, {{"job", job}});
        });
        route("POST", "/api/pacs/query", Access::Admin, "pacs.query", [this](Call& c) {
            static const std::vector<std::string> keys{"patient_id", "patient_name", "study_uid",
                                                       "study_date", "modality",     "accession"};
            if (!c.body.contains("query") || !c.body["query"].is_object())
                throw BadRequestError("body needs an object field \"query\"");
            json fields = json::array();
            for (const auto& [k, v] : c.body["query"].items()) {
                if (std::find(keys.begin(), keys.end(), k) == keys.end())
                    throw BadRequestError("unknown PACS query field \"" + k + "\"");
                if (!v.is_string())
                    throw BadRequestError("PACS query field \"" + k + "\" must be a string");
                fields.push_back(k);  // which fields, never their values
                c.audit["fields"] = fields;
                checkPacsValue(k, v.get<std::string>());
            }
            c.audit["fields"] = fields;
            bool any = false;
            for (const auto& [k, v] : c.body["query"].items())
                any = any || !v.get<std::string>().empty();
            if (!any)
                throw BadRequestError(
                    "a PACS query needs at least one of patient_id, patient_name, "
                    "study_uid, study_date, modality, accession");
            sendJson(c.res, 200, {{"results", backend.pacsQuery(c.body["query"])}});
        });
        route("POST", "/api/ingest/pacs", Access::Admin, "ingest.pacs", [this](Call& c) {
            const std::string& study = stringField(c.body, "study_uid");
            const std::string& series = stringField(c.body, "series_uid");
            if (!isUid(study) || !isUid(series))
                throw BadRequestError(
                    "study_uid and series_uid must be DICOM UIDs (digits and dots)");
            std::string job = backend.startPacsIngest(study, series);
            c.audit["job"] = job;
            sendJson(c.res, 202, {{"job", job}});
        });
        route("GET", std::string("/api/ingest/") + kId, Access::Admin, "",
              [this](Call& c) { sendJson(c.res, 200, backend.ingestProgress(c.matches[1])); });

        // Accounts.
        route("GET", "/api/accounts", Access::Admin, "", [this](Call& c) {
            json list = json::array();
            for (const auto& a : owner.accounts_->list())
                list.push_back({{"name", a.name}, {"role", roleName(a.role)}});
            sendJson(c.res, 200, {{"accounts", list}});
        });
        route("POST", "/api/accounts", Access::Admin, "account.create", [this](Call& c) {
            const std::string& name = stringField(c.body, "name");
            c.audit["account"] = name;
            owner.accounts_->createAccount(name, stringField(c.body, "password"),
                                           parseRole(stringField(c.body, "role")));
            sendJson(c.res, 201, {{"ok", true}});
        });
        route("DELETE", std::string("/api/accounts/") + kId, Access::Admin, "account.remove",
              [this](Call& c) {
                  c.audit["account"] = c.matches[1];
                  if (!owner.accounts_->remove(c.matches[1]))
                      throw NotFoundError("unknown account '" + c.matches[1] + "'");
                  owner.sessions_->removeAccount(c.matches[1]);
                  sendJson(c.res, 200, {{"ok", true}});
              });
    }
};

WebServer::WebServer(WebConfig config, ControlBackend& backend) : config_(std::move(config)) {
    std::error_code ec;
    for (const auto& [what, p] :
         {std::pair{"certificate", config_.certFile}, std::pair{"private key", config_.keyFile}})
        if (p.empty() || !fs::is_regular_file(p, ec))
            throw WebError(std::string("web server ") + what + " not found: " + p.string());
    if (config_.dataDir.empty() || !fs::is_directory(config_.dataDir, ec))
        throw WebError("web data folder not found: " + config_.dataDir.string());
    accounts_ = std::make_unique<AccountStore>(config_.dataDir / "accounts.json", config_.hashCost);
    sessions_ = std::make_unique<SessionStore>(config_.sessions);
    audit_ = std::make_unique<AuditLog>(config_.dataDir / "audit.log", config_.audit);
    impl_ = std::make_unique<Impl>(*this, backend, config_);
    impl_->registerRoutes(config_);
    if (!config_.pageDir.empty() && !fs::is_directory(config_.pageDir, ec))
        throw WebError("web page folder not found: " + config_.pageDir.string());
}

WebServer::~WebServer() {
    stop();
}

void WebServer::start() {
    port_ = impl_->server.start(config_.host, config_.port);
    spdlog::info("control page on https://{}:{}/", config_.host, port_);
}

int WebServer::connections() const {
    return impl_->server.connections();
}

void WebServer::stop() {
    if (impl_) impl_->server.stop();
}

}  // namespace lightbox::web
