/// @brief AccountStore: Argon2id hashes (libsodium crypto_pwhash_str) in a JSON file.
#include "lightbox/web/AccountStore.h"

#include "lightbox/web/Errors.h"

#include "lightbox/brick/AtomicFile.h"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace lightbox::web {

namespace {

void initSodium() {
    if (sodium_init() < 0) throw WebError("libsodium could not be initialised");
}

bool validName(const std::string& name) {
    if (name.empty() || name.size() > 64) return false;
    return std::all_of(name.begin(), name.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
               c == '.' || c == '_' || c == '-';
    });
}

void checkPassword(const std::string& password) {
    if (password.size() < 8) throw WebError("password too short (at least 8 characters)");
    if (password.size() > 1024) throw WebError("password too long (at most 1024 bytes)");
}

}  // namespace

std::string roleName(Role role) {
    return role == Role::Admin ? "admin" : "viewer";
}

Role parseRole(const std::string& name) {
    if (name == "admin") return Role::Admin;
    if (name == "viewer") return Role::Viewer;
    throw WebError("unknown role '" + name + "' (admin or viewer)");
}

HashCost HashCost::minimum() {
    return {crypto_pwhash_OPSLIMIT_MIN, crypto_pwhash_MEMLIMIT_MIN};
}

AccountStore::AccountStore(std::filesystem::path file, HashCost cost)
    : file_(std::move(file)), cost_(cost) {
    initSodium();
    // A random password nobody knows: unknown names are verified against it.
    unsigned char random[16];
    randombytes_buf(random, sizeof random);
    dummyHash_ = hash(std::string(reinterpret_cast<char*>(random), sizeof random));

    std::error_code ec;
    if (!std::filesystem::exists(file_, ec)) return;
    std::ifstream in(file_);
    if (!in) throw WebError(file_.string() + ": cannot be read");
    std::stringstream text;
    text << in.rdbuf();
    try {
        auto j = nlohmann::json::parse(text.str());
        if (j.value("version", 0) != 1) throw WebError(file_.string() + ": unsupported version");
        for (const auto& a : j.at("accounts")) {
            Entry e{a.at("name").get<std::string>(), parseRole(a.at("role").get<std::string>()),
                    a.at("hash").get<std::string>()};
            if (!validName(e.name) || e.hash.rfind("$argon2id$", 0) != 0 || findEntry(e.name))
                throw WebError(file_.string() + ": bad account entry '" + e.name + "'");
            entries_.push_back(std::move(e));
        }
    } catch (const nlohmann::json::exception& e) {
        throw WebError(file_.string() + ": " + e.what());
    } catch (const WebError& e) {
        std::string what = e.what();
        if (what.rfind(file_.string(), 0) == 0) throw;
        throw WebError(file_.string() + ": " + what);
    }
}

std::string AccountStore::hash(const std::string& password) const {
    char out[crypto_pwhash_STRBYTES];
    if (crypto_pwhash_str(out, password.data(), password.size(), cost_.opsLimit, cost_.memLimit) !=
        0)
        throw WebError("password hashing ran out of memory");
    return out;
}

AccountStore::Entry* AccountStore::findEntry(const std::string& name) {
    for (auto& e : entries_)
        if (e.name == name) return &e;
    return nullptr;
}

void AccountStore::save() const {
    nlohmann::json accounts = nlohmann::json::array();
    for (const auto& e : entries_)
        accounts.push_back({{"name", e.name}, {"role", roleName(e.role)}, {"hash", e.hash}});
    const std::string text = nlohmann::json{{"version", 1}, {"accounts", accounts}}.dump(2) + "\n";

    // An exclusive, unguessable temporary (O_EXCL | O_NOFOLLOW, exactly 0600): nothing planted
    // beside the file can redirect the hashes.
    brick::TemporaryFile t;
    try {
        t = brick::createTemporaryBeside(file_, 0600);
    } catch (const std::runtime_error& e) {
        throw WebError(e.what());
    }
    const std::filesystem::path tmp = t.path;
    const int fd = t.fd;
    std::size_t done = 0;
    while (done < text.size()) {
        ssize_t n = ::write(fd, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            int err = errno;
            ::close(fd);
            ::unlink(tmp.c_str());
            throw WebError(tmp.string() + ": write failed: " + std::strerror(err));
        }
        done += static_cast<std::size_t>(n);
    }
    if (::fsync(fd) != 0 || ::close(fd) != 0) {
        ::unlink(tmp.c_str());
        throw WebError(tmp.string() + ": could not be flushed");
    }
    if (::rename(tmp.c_str(), file_.c_str()) != 0) {
        int err = errno;
        ::unlink(tmp.c_str());
        throw WebError(file_.string() + ": rename failed: " + std::strerror(err));
    }
}

void AccountStore::createAccount(const std::string& name, const std::string& password, Role role) {
    if (!validName(name))
        throw WebError("bad account name (1-64 of letters, digits, '.', '_', '-')");
    checkPassword(password);
    std::string h = hash(password);  // slow: outside the lock
    std::lock_guard lock(mutex_);
    if (findEntry(name)) throw WebError("account '" + name + "' exists");
    entries_.push_back({name, role, std::move(h)});
    try {
        save();
    } catch (...) {
        entries_.pop_back();
        throw;
    }
}

std::optional<Account> AccountStore::verify(const std::string& name,
                                            const std::string& password) const {
    std::string h;
    std::optional<Account> account;
    {
        std::lock_guard lock(mutex_);
        for (const auto& e : entries_)
            if (e.name == name) {
                h = e.hash;
                account = Account{e.name, e.role};
            }
    }
    const bool known = account.has_value();
    if (!known) h = dummyHash_;
    bool ok = crypto_pwhash_str_verify(h.c_str(), password.data(), password.size()) == 0;
    if (!ok || !known) return std::nullopt;
    return account;
}

void AccountStore::setPassword(const std::string& name, const std::string& password) {
    checkPassword(password);
    std::string h = hash(password);
    std::lock_guard lock(mutex_);
    Entry* e = findEntry(name);
    if (!e) throw WebError("unknown account '" + name + "'");
    std::swap(e->hash, h);
    try {
        save();
    } catch (...) {
        std::swap(e->hash, h);
        throw;
    }
}

bool AccountStore::remove(const std::string& name) {
    std::lock_guard lock(mutex_);
    auto it = std::find_if(entries_.begin(), entries_.end(),
                           [&](const Entry& e) { return e.name == name; });
    if (it == entries_.end()) return false;
    if (it->role == Role::Admin &&
        std::count_if(entries_.begin(), entries_.end(),
                      [](const Entry& e) { return e.role == Role::Admin; }) == 1)
        throw WebError("the last admin account cannot be removed");
    Entry removed = *it;
    auto pos = entries_.erase(it);
    try {
        save();
    } catch (...) {
        entries_.insert(pos, removed);
        throw;
    }
    return true;
}

std::vector<Account> AccountStore::list() const {
    std::lock_guard lock(mutex_);
    std::vector<Account> out;
    for (const auto& e : entries_) out.push_back({e.name, e.role});
    return out;
}

std::optional<Account> AccountStore::find(const std::string& name) const {
    std::lock_guard lock(mutex_);
    for (const auto& e : entries_)
        if (e.name == name) return Account{e.name, e.role};
    return std::nullopt;
}

std::optional<std::string> AccountStore::ensureAdmin() {
    {
        std::lock_guard lock(mutex_);
        for (const auto& e : entries_)
            if (e.role == Role::Admin) return std::nullopt;
    }
    unsigned char random[18];  // 144 bits, 24 base64url characters
    randombytes_buf(random, sizeof random);
    char text[sodium_base64_ENCODED_LEN(sizeof random, sodium_base64_VARIANT_URLSAFE_NO_PADDING)];
    sodium_bin2base64(text, sizeof text, random, sizeof random,
                      sodium_base64_VARIANT_URLSAFE_NO_PADDING);
    std::string password = text;
    createAccount("admin", password, Role::Admin);
    return password;
}

}  // namespace lightbox::web
