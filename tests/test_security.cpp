// DDS Security credentials: make-credentials.sh output passes the checks, and every kind of bad
// file is refused with a message naming the file and the fault. The "dds:" config section.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hapnet/dds/dds_config.hpp"
#include "hapnet/dds/security.hpp"
#include "temp_dir.hpp"

namespace {

using hapnet::dds::SecuritySettings;
using hapnet::dds::VerifyCredentials;

/// Two independent credential sets (two CAs): those ctest made for the run (the fixture
/// security_test_credentials), or made here once for the suite when run alone.
class Credentials : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (std::filesystem::exists(std::string(HAPNET_TEST_CREDENTIALS) + "/b/governance.p7s")) {
      root_ = HAPNET_TEST_CREDENTIALS;
      return;
    }
    dir_ = new hapnet::test::TempDir();
    root_ = dir_->Path("");
    for (const char* set : {"a", "b"}) {
      const std::string cmd = std::string("bash ") + HAPNET_MAKE_CREDENTIALS + " --out " +
                              dir_->Path(set) + " --prefix t_ --domains 7 >/dev/null 2>&1";
      ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Path(const std::string& set) { return root_ + "/" + set; }
  static SecuritySettings Set(const char* set, const char* identity) {
    return SecuritySettings::FromDirectory(Path(set), identity);
  }
  /// A copy of @p path with the first occurrence of @p from replaced by @p to.
  static std::string Tampered(const std::string& path, const std::string& from,
                              const std::string& to) {
    std::stringstream ss;
    ss << std::ifstream(path).rdbuf();
    std::string text = ss.str();
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from << " not in " << path;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    const std::string out = path + ".tampered";
    std::ofstream(out) << text;
    return out;
  }
  static std::string Refusal(const SecuritySettings& s) {
    try {
      VerifyCredentials(s);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
  static hapnet::test::TempDir* dir_;
  static std::string root_;
};
hapnet::test::TempDir* Credentials::dir_ = nullptr;
std::string Credentials::root_;

TEST_F(Credentials, EveryIdentityOfOneSetPasses) {
  for (const char* id : {"master", "slave", "analyzer"}) {
    EXPECT_EQ(Refusal(Set("a", id)), "") << id;
  }
}

TEST_F(Credentials, TamperedGovernanceIsRefusedNamingTheFile) {
  SecuritySettings s = Set("a", "slave");
  // Weaken the protection: the signature no longer matches the text.
  s.governance = Tampered(s.governance, "ENCRYPT", "NONE");
  const std::string why = Refusal(s);
  EXPECT_NE(why.find("governance " + s.governance), std::string::npos) << why;
  EXPECT_NE(why.find("signature does not verify"), std::string::npos) << why;
}

TEST_F(Credentials, TamperedPermissionsAreRefusedNamingTheFile) {
  SecuritySettings s = Set("a", "analyzer");
  // The analyzer grants itself the master's topic.
  s.permissions = Tampered(s.permissions, "t_modes", "t_master_state");
  const std::string why = Refusal(s);
  EXPECT_NE(why.find("permissions " + s.permissions), std::string::npos) << why;
  EXPECT_NE(why.find("signature does not verify"), std::string::npos) << why;
}

TEST_F(Credentials, DocumentsSignedByAnotherPermissionsCaAreRefused) {
  SecuritySettings s = Set("a", "slave");
  s.governance = Set("b", "slave").governance;
  EXPECT_NE(Refusal(s).find("governance"), std::string::npos);
}

TEST_F(Credentials, CertificateOfAnotherIdentityCaIsRefused) {
  SecuritySettings s = Set("a", "master");
  s.identity_certificate = Set("b", "master").identity_certificate;
  s.private_key = Set("b", "master").private_key;
  const std::string why = Refusal(s);
  EXPECT_NE(why.find("identity certificate " + s.identity_certificate), std::string::npos) << why;
  EXPECT_NE(why.find("does not verify against the identity CA"), std::string::npos) << why;
}

TEST_F(Credentials, KeyOfAnotherIdentityIsRefused) {
  SecuritySettings s = Set("a", "master");
  s.private_key = Set("a", "slave").private_key;
  const std::string why = Refusal(s);
  EXPECT_NE(why.find("private key " + s.private_key), std::string::npos) << why;
  EXPECT_NE(why.find("does not belong"), std::string::npos) << why;
}

TEST_F(Credentials, MissingAndGarbageFilesAreRefused) {
  SecuritySettings s = Set("a", "master");
  s.permissions_ca = Path("nope.pem");
  EXPECT_NE(Refusal(s).find("permissions CA " + s.permissions_ca + ": no such file"),
            std::string::npos);
  s = Set("a", "master");
  hapnet::test::TempDir scratch;
  s.identity_ca = scratch.Write("garbage.pem", "not a certificate\n");
  EXPECT_NE(Refusal(s).find("is not a PEM certificate"), std::string::npos);
}

TEST(DdsConfig, SecuritySectionFromADirectoryWithOverrides) {
  hapnet::test::TempDir dir;
  const std::string cfg = dir.Write("node.yaml",
                                    "dds:\n"
                                    "  domain: 3\n"
                                    "  security:\n"
                                    "    enabled: true\n"
                                    "    directory: creds\n"
                                    "    governance: other/gov.p7s\n");
  auto root = hapnet::config::MapReader::LoadFile(cfg);
  auto d = root.Map("dds");
  const auto s = hapnet::dds::ReadDdsSettings(d, cfg, "slave");
  EXPECT_EQ(s.domain, 3);
  EXPECT_TRUE(s.security.enabled);
  EXPECT_EQ(s.security.identity_certificate, dir.Path("creds/slave.pem"));
  EXPECT_EQ(s.security.permissions, dir.Path("creds/slave-permissions.p7s"));
  EXPECT_EQ(s.security.governance, dir.Path("other/gov.p7s"));
}

TEST(DdsConfig, EnabledWithoutFilesNamesTheKey) {
  hapnet::test::TempDir dir;
  const std::string cfg =
      dir.Write("node.yaml", "dds:\n  security:\n    enabled: true\n    identity: x y\n");
  auto root = hapnet::config::MapReader::LoadFile(cfg);
  auto d = root.Map("dds");
  try {
    (void)hapnet::dds::ReadDdsSettings(d, cfg, "slave");
    FAIL() << "accepted";
  } catch (const hapnet::config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("identity"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("node.yaml:4"), std::string::npos) << e.what();
  }
}

}  // namespace
