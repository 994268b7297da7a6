/// @brief AccountStore: Argon2id hashes that verify, file format and mode, ensureAdmin.
#include "lightbox/web/AccountStore.h"
#include "lightbox/web/Errors.h"

#include "TestData.h"

#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;
using namespace lightbox::web;

namespace {

class AccountStoreTest : public ::testing::Test {
protected:
    void SetUp() override { dir = lightbox::test::scratchDir("web-accounts"); }
    void TearDown() override { fs::remove_all(dir); }
    fs::path dir;
};

TEST_F(AccountStoreTest, HashesVerifyAndAreNotThePassword) {
    AccountStore store(dir / "accounts.json", HashCost::minimum());
    store.createAccount("rad1", "correct horse battery", Role::Viewer);
    store.createAccount("boss", "another long secret", Role::Admin);

    auto ok = store.verify("rad1", "correct horse battery");
    ASSERT_TRUE(ok);
    EXPECT_EQ(ok->name, "rad1");
    EXPECT_EQ(ok->role, Role::Viewer);
    EXPECT_FALSE(store.verify("rad1", "correct horse batterY"));
    EXPECT_FALSE(store.verify("rad1", "another long secret"));  // boss's password
    EXPECT_FALSE(store.verify("nobody", "correct horse battery"));

    // The file holds Argon2id strings that libsodium itself verifies, not the passwords.
    const std::string text = lightbox::test::readFile(dir / "accounts.json");
    EXPECT_EQ(text.find("correct horse battery"), std::string::npos);
    EXPECT_EQ(text.find("another long secret"), std::string::npos);
    auto j = nlohmann::json::parse(text);
    ASSERT_EQ(j["accounts"].size(), 2u);
    for (const auto& a : j["accounts"]) {
        const std::string h = a["hash"];
        EXPECT_EQ(h.rfind("$argon2id$", 0), 0u) << h;
        const std::string pw =
            a["name"] == "rad1" ? "correct horse battery" : "another long secret";
        EXPECT_EQ(crypto_pwhash_str_verify(h.c_str(), pw.data(), pw.size()), 0);
    }
    // Two accounts with the same password still get different (salted) hashes.
    store.createAccount("rad2", "correct horse battery", Role::Viewer);
    j = nlohmann::json::parse(lightbox::test::readFile(dir / "accounts.json"));
    EXPECT_NE(j["accounts"][0]["hash"], j["accounts"][2]["hash"]);

    struct stat st {};
    ASSERT_EQ(::stat((dir / "accounts.json").c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
}

TEST_F(AccountStoreTest, DefaultCostIsInteractiveArgon2id) {
    AccountStore store(dir / "accounts.json");
    store.createAccount("admin", "a password of some length", Role::Admin);
    auto j = nlohmann::json::parse(lightbox::test::readFile(dir / "accounts.json"));
    const std::string h = j["accounts"][0]["hash"];
    // libsodium's own judgement: a hash made with other limits "needs rehash".
    EXPECT_EQ(crypto_pwhash_str_needs_rehash(h.c_str(), crypto_pwhash_OPSLIMIT_INTERACTIVE,
                                             crypto_pwhash_MEMLIMIT_INTERACTIVE),
              0);
}

TEST_F(AccountStoreTest, ChangesPersistAcrossReloads) {
    {
        AccountStore store(dir / "accounts.json", HashCost::minimum());
        store.createAccount("admin", "first password", Role::Admin);
        store.createAccount("rad1", "viewer password", Role::Viewer);
        store.setPassword("rad1", "second password");
        store.createAccount("temp", "temporary one", Role::Viewer);
        EXPECT_TRUE(store.remove("temp"));
        EXPECT_FALSE(store.remove("temp"));
    }
    AccountStore again(dir / "accounts.json", HashCost::minimum());
    ASSERT_EQ(again.list().size(), 2u);
    EXPECT_TRUE(again.verify("admin", "first password"));
    EXPECT_FALSE(again.verify("rad1", "viewer password"));
    EXPECT_TRUE(again.verify("rad1", "second password"));
    EXPECT_FALSE(again.find("temp"));
    // No temporary file left behind.
    int files = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
    EXPECT_EQ(files, 1);
}

TEST_F(AccountStoreTest, RefusesBadInput) {
    AccountStore store(dir / "accounts.json", HashCost::minimum());
    EXPECT_THROW(store.createAccount("a b", "long enough", Role::Viewer), WebError);
    EXPECT_THROW(store.createAccount("", "long enough", Role::Viewer), WebError);
    EXPECT_THROW(store.createAccount("../x", "long enough", Role::Viewer), WebError);
    EXPECT_THROW(store.createAccount("ok", "short", Role::Viewer), WebError);
    store.createAccount("ok", "long enough", Role::Admin);
    EXPECT_THROW(store.createAccount("ok", "long enough", Role::Viewer), WebError);
    EXPECT_THROW(store.setPassword("missing", "long enough"), WebError);
    EXPECT_THROW(store.remove("ok"), WebError);  // the last admin
    EXPECT_THROW(parseRole("root"), WebError);
}

TEST_F(AccountStoreTest, CorruptFileIsOneLineError) {
    std::ofstream(dir / "accounts.json") << "{\"version\": 1, \"accounts\": [{\"name\": 3}]}";
    try {
        AccountStore store(dir / "accounts.json", HashCost::minimum());
        FAIL() << "no error";
    } catch (const WebError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("accounts.json"), std::string::npos) << what;
        EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
    std::ofstream(dir / "accounts.json") << "not json";
    EXPECT_THROW(AccountStore(dir / "accounts.json", HashCost::minimum()), WebError);
}

TEST_F(AccountStoreTest, EnsureAdminCreatesOnceAndReturnsThePassword) {
    AccountStore store(dir / "accounts.json", HashCost::minimum());
    store.createAccount("rad1", "viewer password", Role::Viewer);
    auto password = store.ensureAdmin();
    ASSERT_TRUE(password);
    EXPECT_GE(password->size(), 20u);
    auto admin = store.verify("admin", *password);
    ASSERT_TRUE(admin);
    EXPECT_EQ(admin->role, Role::Admin);
    EXPECT_FALSE(store.ensureAdmin());  // exists now: nothing to print
    AccountStore reloaded(dir / "accounts.json", HashCost::minimum());
    EXPECT_FALSE(reloaded.ensureAdmin());
    EXPECT_TRUE(reloaded.verify("admin", *password));
    // Another store starts its own admin with a different password.
    fs::create_directories(dir / "other");
    AccountStore other(dir / "other" / "accounts.json", HashCost::minimum());
    auto second = other.ensureAdmin();
    ASSERT_TRUE(second);
    EXPECT_NE(*second, *password);
}

TEST_F(AccountStoreTest, APlantedLinkAtThePredictableTemporaryCannotRedirectTheHashes) {
    // A process-id-only temporary name, linked by another user to a file of theirs.
    const fs::path victim = dir / "victim.txt";
    std::ofstream(victim) << "precious\n";
    fs::create_symlink(victim, dir / ("accounts.json.tmp." + std::to_string(::getpid())));
    AccountStore store(dir / "accounts.json", HashCost::minimum());
    store.createAccount("rad1", "correct horse battery", Role::Viewer);
    EXPECT_EQ(lightbox::test::readFile(victim), "precious\n") << "the hashes went through the link";
    EXPECT_TRUE(store.verify("rad1", "correct horse battery"));
    AccountStore reloaded(dir / "accounts.json", HashCost::minimum());
    EXPECT_TRUE(reloaded.verify("rad1", "correct horse battery"));
}

}  // namespace
