/// @brief Test fixture: a real Orthanc PACS on loopback in a scratch folder, fed by storescu.
#pragma once

#include "TestData.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace lightbox::test {

/// A TCP port that was free on 127.0.0.1 a moment ago (the kernel's pick).
inline std::uint16_t freeTcpPort() {
    int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) throw std::runtime_error("socket() failed");
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof addr;
    std::uint16_t port = 0;
    if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
        port = ntohs(addr.sin_port);
    ::close(fd);
    if (port == 0) throw std::runtime_error("no free TCP port on 127.0.0.1");
    return port;
}

/// Connects to 127.0.0.1:port; returns the socket or -1.
inline int connectLoopback(std::uint16_t port) {
    int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return -1;
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = htons(port);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
        ::close(fd);
        return -1;
    }
    return fd;
}

/// True for a file with the DICOM Part 10 preamble ("DICM" at byte 128).
inline bool looksLikeDicom(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    char buf[132] = {};
    return in.read(buf, sizeof buf) && std::memcmp(buf + 128, "DICM", 4) == 0;
}

/// The full path of an executable: as given if it has a '/', else searched in PATH.
inline std::string findExecutable(const std::string& name) {
    if (name.find('/') != std::string::npos) return name;
    const char* path = std::getenv("PATH");
    std::stringstream dirs(path ? path : "/usr/bin:/bin");
    for (std::string dir; std::getline(dirs, dir, ':');) {
        const auto candidate = std::filesystem::path(dir.empty() ? "." : dir) / name;
        if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    }
    throw std::runtime_error(name + " not found in PATH");
}

/// Runs args[0] with extra environment variables, stdout and stderr appended to logFile, and
/// returns the pid. The child gets SIGKILL if the thread that spawned it dies, so a test
/// killed by ctest's timeout leaves no Orthanc behind (so spawn from a long-lived thread).
inline pid_t spawnProcess(const std::vector<std::string>& args,
                          const std::filesystem::path& logFile,
                          const std::map<std::string, std::string>& extraEnv = {}) {
    // Everything the child needs is built before fork(): after it, only async-signal-safe calls.
    const std::string exe = findExecutable(args.at(0));
    std::vector<std::string> env;
    for (char** e = environ; *e; ++e) {
        const std::string kv = *e;
        if (!extraEnv.count(kv.substr(0, kv.find('=')))) env.push_back(kv);
    }
    for (const auto& [k, v] : extraEnv) env.push_back(k + "=" + v);
    std::vector<char*> argv, envp;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    for (const auto& e : env) envp.push_back(const_cast<char*>(e.c_str()));
    envp.push_back(nullptr);
    const std::string log = logFile.string();
    const pid_t parent = ::getpid();

    const pid_t pid = ::fork();
    if (pid < 0)
        throw std::runtime_error("cannot fork for " + args[0] + ": " + std::strerror(errno));
    if (pid == 0) {
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
        const int in = ::open("/dev/null", O_RDONLY);
        const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (in < 0 || out < 0) ::_exit(126);
        ::dup2(in, STDIN_FILENO);
        ::dup2(out, STDOUT_FILENO);
        ::dup2(out, STDERR_FILENO);
        ::execve(exe.c_str(), argv.data(), envp.data());
        ::_exit(127);
    }
    return pid;
}

/// The last lines of a log, to put in an exception message.
inline std::string logTail(const std::filesystem::path& logFile, std::size_t lines = 8) {
    std::ifstream in(logFile);
    std::vector<std::string> all;
    for (std::string l; std::getline(in, l);) all.push_back(l);
    std::string out;
    for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i)
        out += all[i] + " | ";
    return out;
}

/// A real Orthanc (/usr/sbin/Orthanc) on loopback with its own generated configuration,
/// storage and index in a scratch folder, and free DICOM and HTTP ports.
///
///   OrthancServer pacs;                       // AET "LBX-ORTHANC"
///   auto movePort = pacs.addModality("LIGHTBOX");  // before start(): may query and be moved to
///   pacs.start();
///   pacs.storeFolder(dataDir() / "dicom/ct-abdomen-philips");
///
/// Security is that of a small hospital PACS: only registered modalities (addModality, plus
/// storeAet() for storescu) connecting from 127.0.0.1 may echo, store, find, get or move, and
/// the called AET must be aet(). HTTP accepts loopback clients only. Orthanc 1.10 has no DICOM
/// bind address, so its DICOM port listens on all interfaces but refuses other hosts' AETs.
/// The destructor stops Orthanc (SIGTERM, then SIGKILL after 20 s) and removes the folder.
class OrthancServer {
public:
    explicit OrthancServer(std::string aet = "LBX-ORTHANC") : aet_(std::move(aet)) {
        static std::atomic<int> counter{0};
        folder_ = scratchDir("orthanc-" + std::to_string(counter++));
        modalities_["storescu"] = {storeAet(), 0};
    }
    ~OrthancServer() {
        stop();
        std::error_code ec;
        std::filesystem::remove_all(folder_, ec);
    }
    OrthancServer(const OrthancServer&) = delete;
    OrthancServer& operator=(const OrthancServer&) = delete;

    /// Registers a remote modality (host 127.0.0.1) that may query, retrieve and be the
    /// destination of a C-MOVE on the returned port (port 0 = pick a free one). Before start().
    std::uint16_t addModality(const std::string& aet, std::uint16_t port = 0) {
        if (pid_ > 0) throw std::logic_error("OrthancServer::addModality after start()");
        if (port == 0) port = freeTcpPort();
        modalities_["m" + std::to_string(modalities_.size())] = {aet, port};
        return port;
    }

    void start() {
        if (pid_ > 0) return;
        std::string lastError;
        // A port picked free may be taken again before Orthanc binds it: retry with new ones.
        for (int attempt = 0; attempt < 3; ++attempt) {
            dicomPort_ = freeTcpPort();
            httpPort_ = freeTcpPort();
            writeConfig();
            pid_ = spawnProcess({"/usr/sbin/Orthanc", configFile().string()}, logFile(),
                                {{"TCP_NODELAY", "1"}});
            if (waitReady(std::chrono::seconds(30), lastError)) return;
            stop();
        }
        throw std::runtime_error("Orthanc did not start: " + lastError + " log: " +
                                 logTail(logFile()));
    }

    void stop() {
        if (pid_ <= 0) return;
        ::kill(pid_, SIGTERM);
        int status = 0;
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
        while (::waitpid(pid_, &status, WNOHANG) == 0) {
            if (std::chrono::steady_clock::now() > deadline) {
                ::kill(pid_, SIGKILL);
                ::waitpid(pid_, &status, 0);
                break;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        pid_ = -1;
    }

    bool running() const { return pid_ > 0; }
    const std::string& aet() const { return aet_; }
    std::uint16_t dicomPort() const { return dicomPort_; }
    std::uint16_t httpPort() const { return httpPort_; }
    std::string host() const { return "127.0.0.1"; }
    /// The calling AET storeFolder() uses; registered as a modality.
    static std::string storeAet() { return "LBX-STORESCU"; }
    const std::filesystem::path& folder() const { return folder_; }
    std::filesystem::path logFile() const { return folder_ / "orthanc.log"; }
    std::filesystem::path configFile() const { return folder_ / "orthanc.json"; }

    /// Stores every DICOM Part 10 file under dir (recursively; other files are skipped) with
    /// DCMTK's storescu. Returns the number of files sent; throws if storescu fails.
    std::size_t storeFolder(const std::filesystem::path& dir) {
        std::vector<std::filesystem::path> files;
        for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
            if (e.is_regular_file() && looksLikeDicom(e.path())) files.push_back(e.path());
        std::sort(files.begin(), files.end());
        if (files.empty()) throw std::runtime_error("no DICOM file under " + dir.string());
        return storeFiles(files);
    }

    std::size_t storeFiles(const std::vector<std::filesystem::path>& files) {
        if (pid_ <= 0) throw std::logic_error("OrthancServer::storeFiles before start()");
        const auto log = folder_ / "storescu.log";
        const auto cfg = writeStorescuConfig();
        for (std::size_t begin = 0; begin < files.size(); begin += 500) {
            std::vector<std::string> args = {"storescu", "-aet", storeAet(), "-aec", aet_,
                                             "-xf", cfg.string(), "Lightbox",
                                             "-to", "10", "-ta", "10", "-td", "60",
                                             host(), std::to_string(dicomPort_)};
            for (std::size_t i = begin; i < std::min(files.size(), begin + 500); ++i)
                args.push_back(files[i].string());
            const pid_t pid = spawnProcess(args, log, {{"TCP_NODELAY", "1"}});
            int status = 0;
            ::waitpid(pid, &status, 0);
            if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
                throw std::runtime_error("storescu failed: " + logTail(log));
        }
        return files.size();
    }

    /// GET on the REST API (loopback, HTTP/1.0); returns the body, throws unless 200.
    std::string httpGet(const std::string& path) const {
        std::string error;
        std::string body;
        if (!httpGetOnce(path, body, error)) throw std::runtime_error(error);
        return body;
    }

private:
    struct Modality {
        std::string aet;
        std::uint16_t port;
    };

    bool httpGetOnce(const std::string& path, std::string& body, std::string& error) const {
        const int fd = connectLoopback(httpPort_);
        if (fd < 0) {
            error = "cannot connect to Orthanc HTTP port " + std::to_string(httpPort_);
            return false;
        }
        timeval tv{10, 0};
        ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        const std::string req = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
        std::string response;
        if (::send(fd, req.data(), req.size(), MSG_NOSIGNAL) == ssize_t(req.size())) {
            char buf[4096];
            for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) response.append(buf, n);
        }
        ::close(fd);
        if (response.rfind("HTTP/1.", 0) != 0 || response.find(" 200 ") == std::string::npos ||
            response.find(" 200 ") > response.find("\r\n")) {
            error = "HTTP GET " + path + " failed: " + response.substr(0, response.find("\r\n"));
            return false;
        }
        const auto start = response.find("\r\n\r\n");
        body = start == std::string::npos ? std::string() : response.substr(start + 4);
        return true;
    }

    bool waitReady(std::chrono::seconds timeout, std::string& error) {
        const auto deadline = std::chrono::steady_clock::now() + timeout;
        while (std::chrono::steady_clock::now() < deadline) {
            int status = 0;
            if (::waitpid(pid_, &status, WNOHANG) == pid_) {
                pid_ = -1;
                error = "Orthanc exited during start-up";
                return false;
            }
            const int fd = connectLoopback(dicomPort_);
            if (fd >= 0) {
                ::close(fd);
                std::string body;
                // /system answers once the REST API, and so the whole server, is up.
                if (httpGetOnce("/system", body, error) &&
                    body.find("\"DicomAet\" : \"" + aet_ + "\"") != std::string::npos)
                    return true;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(25));
        }
        error = "not ready after " + std::to_string(timeout.count()) + " s";
        return false;
    }

    static std::string jsonString(const std::string& s) {
        std::string out = "\"";
        for (char c : s) {
            if (c == '"' || c == '\\') out += '\\';
            out += c;
        }
        return out + "\"";
    }

    /// storescu proposes only what it is told; one context per (SOP class, transfer syntax)
    /// lets every file go as it is stored (no decompression on the way into the PACS).
    std::filesystem::path writeStorescuConfig() const {
        static const char* syntaxes[] = {
            "1.2.840.10008.1.2.1",    "1.2.840.10008.1.2",      "1.2.840.10008.1.2.4.90",
            "1.2.840.10008.1.2.4.91", "1.2.840.10008.1.2.4.80", "1.2.840.10008.1.2.4.81",
            "1.2.840.10008.1.2.4.50", "1.2.840.10008.1.2.4.51", "1.2.840.10008.1.2.4.57",
            "1.2.840.10008.1.2.4.70", "1.2.840.10008.1.2.5",    "1.2.840.10008.1.2.1.99"};
        // CT, MR, enhanced CT/MR, SEG, secondary capture, PET, XA, legacy converted CT/MR:
        // 10 classes x 12 syntaxes stays under the 128 contexts of one association.
        static const char* classes[] = {
            "1.2.840.10008.5.1.4.1.1.2",     "1.2.840.10008.5.1.4.1.1.4",
            "1.2.840.10008.5.1.4.1.1.2.1",   "1.2.840.10008.5.1.4.1.1.4.1",
            "1.2.840.10008.5.1.4.1.1.66.4",  "1.2.840.10008.5.1.4.1.1.7",
            "1.2.840.10008.5.1.4.1.1.128",   "1.2.840.10008.5.1.4.1.1.12.1",
            "1.2.840.10008.5.1.4.1.1.2.2",   "1.2.840.10008.5.1.4.1.1.4.4"};
        const auto path = folder_ / "storescu.cfg";
        std::ofstream out(path);
        out << "[[TransferSyntaxes]]\n";
        for (std::size_t t = 0; t < std::size(syntaxes); ++t)
            out << "[TS" << t << "]\nTransferSyntax1 = " << syntaxes[t] << "\n";
        out << "[[PresentationContexts]]\n[Lightbox]\n";
        int n = 0;
        for (const char* c : classes)
            for (std::size_t t = 0; t < std::size(syntaxes); ++t)
                out << "PresentationContext" << ++n << " = " << c << "\\TS" << t << "\n";
        out << "[[Profiles]]\n[Lightbox]\nPresentationContexts = Lightbox\n";
        if (!out) throw std::runtime_error("cannot write " + path.string());
        return path;
    }

    void writeConfig() const {
        std::ostringstream modalities;
        bool first = true;
        for (const auto& [name, m] : modalities_) {
            modalities << (first ? "" : ",\n") << "    " << jsonString(name) << " : { \"AET\" : "
                       << jsonString(m.aet) << ", \"Host\" : \"127.0.0.1\", \"Port\" : "
                       << (m.port ? m.port : 104) << " }";
            first = false;
        }
        std::ofstream out(configFile());
        out << "{\n"
            << "  \"Name\" : " << jsonString("lightbox-test-" + aet_) << ",\n"
            << "  \"StorageDirectory\" : " << jsonString((folder_ / "storage").string()) << ",\n"
            << "  \"IndexDirectory\" : " << jsonString((folder_ / "index").string()) << ",\n"
            << "  \"DicomAet\" : " << jsonString(aet_) << ",\n"
            << "  \"DicomPort\" : " << dicomPort_ << ",\n"
            << "  \"HttpPort\" : " << httpPort_ << ",\n"
            << "  \"RemoteAccessAllowed\" : false,\n"
            << "  \"AuthenticationEnabled\" : false,\n"
            << "  \"DicomCheckCalledAet\" : true,\n"
            << "  \"DicomCheckModalityHost\" : true,\n"
            << "  \"DicomAlwaysAllowEcho\" : false,\n"
            << "  \"DicomAlwaysAllowStore\" : false,\n"
            << "  \"DicomAlwaysAllowFind\" : false,\n"
            << "  \"DicomAlwaysAllowGet\" : false,\n"
            << "  \"DicomAlwaysAllowMove\" : false,\n"
            << "  \"DicomScuTimeout\" : 10,\n"
            << "  \"DicomScpTimeout\" : 30,\n"
            << "  \"Plugins\" : [],\n"
            << "  \"LuaScripts\" : [],\n"
            << "  \"SaveJobs\" : false,\n"
            << "  \"SyncStorageArea\" : false,\n"
            << "  \"StorageCompression\" : false,\n"
            << "  \"OrthancExplorerEnabled\" : false,\n"
            << "  \"WebDavEnabled\" : false,\n"
            << "  \"MetricsEnabled\" : false,\n"
            << "  \"DeidentifyLogs\" : true,\n"
            << "  \"DicomModalities\" : {\n" << modalities.str() << "\n  }\n"
            << "}\n";
        if (!out) throw std::runtime_error("cannot write " + configFile().string());
    }

    std::string aet_;
    std::filesystem::path folder_;
    std::map<std::string, Modality> modalities_;
    std::uint16_t dicomPort_ = 0;
    std::uint16_t httpPort_ = 0;
    pid_t pid_ = -1;
};

}  // namespace lightbox::test
