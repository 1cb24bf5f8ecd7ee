#include "hapnet/dds/security.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <memory>

#include "hapnet/dds/dds.hpp"

namespace hapnet::dds {
namespace {

template <class T, void (*F)(T*)>
struct Deleter {
  void operator()(T* p) const noexcept { F(p); }
};
using BioPtr = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using X509Ptr = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using KeyPtr = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using StorePtr = std::unique_ptr<X509_STORE, Deleter<X509_STORE, X509_STORE_free>>;
using StoreCtxPtr = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7Ptr = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;

/// The queued OpenSSL errors as one line (and the queue emptied).
std::string OpensslErrors() {
  std::string out;
  char buf[256];
  while (const unsigned long e = ERR_get_error()) {
    ERR_error_string_n(e, buf, sizeof(buf));
    if (!out.empty()) out += "; ";
    out += buf;
  }
  return out.empty() ? "no detail from OpenSSL" : out;
}

[[noreturn]] void Refuse(const std::string& role, const std::string& path,
                         const std::string& what) {
  throw DdsError("DDS Security: " + role + " " + path + ": " + what);
}

BioPtr OpenFile(const std::string& role, const std::string& path) {
  if (path.empty()) Refuse(role, "(not set)", "no file given");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    Refuse(role, path,
           "no such file (deploy/security/make-credentials.sh --out <folder> writes the "
           "credentials; dds.security.directory or --security-dir names the folder)");
  }
  BioPtr bio(BIO_new_file(path.c_str(), "r"));
  if (!bio) Refuse(role, path, "cannot be read: " + OpensslErrors());
  return bio;
}

X509Ptr ReadCertificate(const std::string& role, const std::string& path) {
  BioPtr bio = OpenFile(role, path);
  X509Ptr cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) Refuse(role, path, "is not a PEM certificate (" + OpensslErrors() + ")");
  return cert;
}

std::string Subject(const X509* cert) {
  BioPtr bio(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(bio.get(), X509_get_subject_name(cert), 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

StorePtr StoreOf(X509* ca) {
  StorePtr store(X509_STORE_new());
  if (!store || X509_STORE_add_cert(store.get(), ca) != 1) {
    throw DdsError("DDS Security: cannot build a certificate store: " + OpensslErrors());
  }
  return store;
}

/// The CA signed @p cert, and @p cert is valid now.
void VerifyIssued(X509* ca, const std::string& ca_path, X509* cert, const std::string& role,
                  const std::string& path) {
  StorePtr store = StoreOf(ca);
  StoreCtxPtr ctx(X509_STORE_CTX_new());
  if (!ctx || X509_STORE_CTX_init(ctx.get(), store.get(), cert, nullptr) != 1) {
    throw DdsError("DDS Security: cannot set up certificate verification: " + OpensslErrors());
  }
  if (X509_verify_cert(ctx.get()) != 1) {
    const int err = X509_STORE_CTX_get_error(ctx.get());
    Refuse(role, path,
           std::string("does not verify against the identity CA ") + ca_path + " (" +
               X509_verify_cert_error_string(err) + "); subject " + Subject(cert));
  }
}

/// The document's S/MIME signature verifies against the permissions CA.
void VerifySigned(X509* ca, const std::string& ca_path, const std::string& role,
                  const std::string& path) {
  BioPtr bio = OpenFile(role, path);
  BIO* content = nullptr;
  Pkcs7Ptr p7(SMIME_read_PKCS7(bio.get(), &content));
  BioPtr content_owner(content);
  if (!p7) {
    Refuse(role, path, "is not an S/MIME signed document (" + OpensslErrors() + ")");
  }
  StorePtr store = StoreOf(ca);
  // As in Cyclone, the signer must be fit for S/MIME signing (keyUsage digitalSignature).
  BioPtr out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content, out.get(), PKCS7_TEXT) != 1) {
    Refuse(role, path,
           "signature does not verify against the permissions CA " + ca_path +
               " (tampered, or signed by another CA): " + OpensslErrors());
  }
}

std::atomic<std::uint64_t> g_security_messages{0};

bool IsSecurityMessage(const char* m) noexcept {
  static const char* const kWords[] = {"ecurity",    "andshake",  "ertificate",     "ermission",
                                       "uthenticat", "overnance", "access control", "not allowed"};
  for (const char* w : kWords) {
    if (std::strstr(m, w) != nullptr) return true;
  }
  return false;
}

void CycloneLogSinkImpl(const dds_log_data_t* d) {
  std::string_view text(d->message, d->size);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.remove_suffix(1);
  if (text.empty()) return;
  const std::string line(text);
  const bool security = IsSecurityMessage(line.c_str());
  if (security) g_security_messages.fetch_add(1, std::memory_order_relaxed);
  // This runs on Cyclone's receive threads: a peer that keeps failing the handshake must not
  // turn into a flood of log I/O there, so at most kMaxLinesPerSecond lines, the rest counted.
  constexpr int kMaxLinesPerSecond = 20;
  static std::atomic<std::int64_t> window_s{0};
  static std::atomic<int> lines{0};
  static std::atomic<std::uint64_t> suppressed{0};
  const std::int64_t now_s = dds_time() / DDS_NSECS_IN_SEC;
  if (window_s.exchange(now_s) != now_s) {
    lines = 0;
    if (const std::uint64_t n = suppressed.exchange(0)) {
      spdlog::warn("cyclone: {} more messages suppressed", n);
    }
  }
  if (++lines > kMaxLinesPerSecond) {
    ++suppressed;
    return;
  }
  const char* tag = security ? "cyclone security" : "cyclone";
  if (d->priority & (DDS_LC_FATAL | DDS_LC_ERROR)) {
    spdlog::error("{}: {}", tag, line);
  } else if (d->priority & DDS_LC_WARNING) {
    spdlog::warn("{}: {}", tag, line);
  } else {
    spdlog::info("{}: {}", tag, line);
  }
}

}  // namespace

// Called from Cyclone's C code, with its log lock held: nothing may escape.
void CycloneLogSink(void*, const dds_log_data_t* d) noexcept {
  try {
    CycloneLogSinkImpl(d);
  } catch (...) {
  }
}

SecuritySettings SecuritySettings::FromDirectory(const std::string& directory,
                                                 const std::string& identity) {
  const std::filesystem::path d(directory);
  SecuritySettings s;
  s.enabled = true;
  s.identity_ca = (d / "identity_ca.pem").string();
  s.identity_certificate = (d / (identity + ".pem")).string();
  s.private_key = (d / (identity + ".key")).string();
  s.permissions_ca = (d / "permissions_ca.pem").string();
  s.governance = (d / "governance.p7s").string();
  s.permissions = (d / (identity + "-permissions.p7s")).string();
  return s;
}

void VerifyCredentials(const SecuritySettings& s) {
  ERR_clear_error();  // so that only this check's errors end up in its messages
  X509Ptr identity_ca = ReadCertificate("identity CA", s.identity_ca);
  X509Ptr cert = ReadCertificate("identity certificate", s.identity_certificate);
  VerifyIssued(identity_ca.get(), s.identity_ca, cert.get(), "identity certificate",
               s.identity_certificate);
  {
    BioPtr bio = OpenFile("private key", s.private_key);
    KeyPtr key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
    if (!key) {
      Refuse("private key", s.private_key,
             "is not an unencrypted PEM private key (" + OpensslErrors() + ")");
    }
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
      ERR_clear_error();
      Refuse("private key", s.private_key,
             "does not belong to the identity certificate " + s.identity_certificate);
    }
  }
  X509Ptr permissions_ca = ReadCertificate("permissions CA", s.permissions_ca);
  VerifySigned(permissions_ca.get(), s.permissions_ca, "governance", s.governance);
  VerifySigned(permissions_ca.get(), s.permissions_ca, "permissions", s.permissions);
}

void SetSecurityQos(const SecuritySettings& s, dds_qos_t* qos) {
  const auto uri = [](const std::string& p) {
    return "file:" + std::filesystem::absolute(p).lexically_normal().string();
  };
  const struct {
    const char* name;
    std::string value;
  } props[] = {
      {"dds.sec.auth.library.path", "dds_security_auth"},
      {"dds.sec.auth.library.init", "init_authentication"},
      {"dds.sec.auth.library.finalize", "finalize_authentication"},
      {"dds.sec.crypto.library.path", "dds_security_crypto"},
      {"dds.sec.crypto.library.init", "init_crypto"},
      {"dds.sec.crypto.library.finalize", "finalize_crypto"},
      {"dds.sec.access.library.path", "dds_security_ac"},
      {"dds.sec.access.library.init", "init_access_control"},
      {"dds.sec.access.library.finalize", "finalize_access_control"},
      {"dds.sec.auth.identity_ca", uri(s.identity_ca)},
      {"dds.sec.auth.identity_certificate", uri(s.identity_certificate)},
      {"dds.sec.auth.private_key", uri(s.private_key)},
      {"dds.sec.access.permissions_ca", uri(s.permissions_ca)},
      {"dds.sec.access.governance", uri(s.governance)},
      {"dds.sec.access.permissions", uri(s.permissions)},
  };
  for (const auto& p : props) dds_qset_prop(qos, p.name, p.value.c_str());
}

void RouteCycloneLog() {
  static const bool done = [] {
    dds_set_log_sink(CycloneLogSink, nullptr);
    return true;
  }();
  (void)done;
}

std::uint64_t SecurityMessageCount() noexcept {
  return g_security_messages.load(std::memory_order_relaxed);
}

}  // namespace hapnet::dds
