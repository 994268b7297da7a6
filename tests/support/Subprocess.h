/// @brief Runs a program as a child process and collects its exit status, output and peak RSS.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace lightbox::test {

struct ProcessResult {
    int exitCode = -1;  ///< -signal when killed
    std::string out, err;
    long peakRssKiB = 0;
};

/// A running child whose stdout/stderr go to files in `logDir`.
class Subprocess {
public:
    Subprocess(const std::vector<std::string>& argv, const std::filesystem::path& logDir) {
        static int counter = 0;
        const std::string stem = std::to_string(::getpid()) + "-" + std::to_string(counter++);
        outPath_ = logDir / (stem + ".out");
        errPath_ = logDir / (stem + ".err");
        pid_ = ::fork();
        if (pid_ < 0) throw std::runtime_error("fork failed");
        if (pid_ == 0) {
            const int o = ::open(outPath_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            const int e = ::open(errPath_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            ::dup2(o, 1);
            ::dup2(e, 2);
            std::vector<char*> args;
            for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
            args.push_back(nullptr);
            ::execvp(args[0], args.data());
            ::_exit(127);
        }
    }
    ~Subprocess() {
        if (pid_ > 0 && !reaped_) {
            ::kill(pid_, SIGKILL);
            wait();
        }
    }
    pid_t pid() const { return pid_; }
    /// What it has written to stderr so far (a test waits for a log line in it).
    std::string errSoFar() const { return slurp(errPath_); }
    /// Waits until stderr holds `line` or the process has ended; the bound is only a failure's.
    bool waitForErr(const std::string& line, std::chrono::seconds bound = std::chrono::seconds(300)) const {
        const auto until = std::chrono::steady_clock::now() + bound;
        while (std::chrono::steady_clock::now() < until) {
            if (errSoFar().find(line) != std::string::npos) return true;
            if (exited()) return errSoFar().find(line) != std::string::npos;
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        return false;
    }
    void kill(int sig) { ::kill(pid_, sig); }
    /// True once the process has ended; it stays unreaped, so wait() still reports it.
    bool exited() const {
        siginfo_t info{};
        return ::waitid(P_PID, static_cast<id_t>(pid_), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
               info.si_pid == pid_;
    }
    ProcessResult wait() {
        int status = 0;
        struct rusage ru{};
        ::wait4(pid_, &status, 0, &ru);
        reaped_ = true;
        ProcessResult r;
        r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
        r.peakRssKiB = ru.ru_maxrss;
        r.out = slurp(outPath_);
        r.err = slurp(errPath_);
        std::error_code ec;
        std::filesystem::remove(outPath_, ec);
        std::filesystem::remove(errPath_, ec);
        return r;
    }

private:
    static std::string slurp(const std::filesystem::path& p) {
        std::ifstream f(p);
        std::stringstream s;
        s << f.rdbuf();
        return s.str();
    }
    pid_t pid_ = -1;
    bool reaped_ = false;
    std::filesystem::path outPath_, errPath_;
};

inline ProcessResult runProcess(const std::vector<std::string>& argv,
                                const std::filesystem::path& logDir = std::filesystem::temp_directory_path()) {
    Subprocess p(argv, logDir);
    return p.wait();
}

}  // namespace lightbox::test
