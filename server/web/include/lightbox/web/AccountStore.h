/// @brief Admin and viewer accounts, Argon2id-hashed, in <data>/accounts.json.
#pragma once

#include <cstddef>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace lightbox::web {

enum class Role { Viewer, Admin };

std::string roleName(Role role);
/// "admin" or "viewer"; anything else throws WebError.
Role parseRole(const std::string& name);

struct Account {
    std::string name;
    Role role = Role::Viewer;
};

/// Cost of the Argon2id hashes. Defaults are libsodium's INTERACTIVE limits; tests may use
/// the minimum so that many logins stay fast. verify() reads the cost from each stored hash.
struct HashCost {
    unsigned long long opsLimit = 2;           // crypto_pwhash_OPSLIMIT_INTERACTIVE
    std::size_t memLimit = 64u * 1024 * 1024;  // crypto_pwhash_MEMLIMIT_INTERACTIVE
    static HashCost minimum();                 // crypto_pwhash_*_MIN, for tests only
};

/// The accounts file: {"version": 1, "accounts": [{"name", "role", "hash"}]}, where hash is a
/// crypto_pwhash_str string. Every change rewrites the file through a temporary file and a
/// rename, mode 600. Thread-safe.
class AccountStore {
public:
    /// Loads `file` if it exists (a corrupt file throws WebError naming it), else starts empty.
    explicit AccountStore(std::filesystem::path file, HashCost cost = {});

    /// Names: 1-64 of [A-Za-z0-9._-]; passwords: 8-1024 bytes. Throws WebError on a bad name,
    /// a short password or an existing name.
    void createAccount(const std::string& name, const std::string& password, Role role);
    /// The account when the name exists and the password matches its hash. Unknown names
    /// cost one hash verification too, so timing does not tell which names exist.
    std::optional<Account> verify(const std::string& name, const std::string& password) const;
    /// Throws WebError for an unknown name or a short password.
    void setPassword(const std::string& name, const std::string& password);
    /// False when the name is unknown. Removing the last admin throws WebError.
    bool remove(const std::string& name);
    std::vector<Account> list() const;
    std::optional<Account> find(const std::string& name) const;

    /// When no admin account exists, creates "admin" with a generated password and returns
    /// that password (the only time it is visible); else nullopt.
    std::optional<std::string> ensureAdmin();

    const std::filesystem::path& file() const { return file_; }

private:
    struct Entry {
        std::string name;
        Role role;
        std::string hash;
    };
    std::string hash(const std::string& password) const;
    void save() const;  // mutex_ held
    Entry* findEntry(const std::string& name);

    std::filesystem::path file_;
    HashCost cost_;
    std::string dummyHash_;  // verified against for unknown names
    mutable std::mutex mutex_;
    std::vector<Entry> entries_;
};

}  // namespace lightbox::web
