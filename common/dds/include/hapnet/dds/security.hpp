#pragma once
/// @file
/// DDS Security (OMG DDS Security 1.1 through Cyclone's builtin plugins) for hapnet
/// participants: authentication with an identity CA, access control with a signed governance
/// document and per-participant signed permissions, and AES-GCM protection of discovery,
/// liveliness and data. deploy/security/make-credentials.sh writes the files.

#include <dds/dds.h>

#include <string>
#include <vector>

namespace hapnet::dds {

/// The credentials of one participant. Paths are absolute or relative to the working directory.
struct SecuritySettings {
  bool enabled = false;
  std::string identity_ca;           ///< Identity CA certificate (PEM).
  std::string identity_certificate;  ///< This participant's certificate, issued by identity_ca.
  std::string private_key;           ///< Its private key (PEM, not encrypted).
  std::string permissions_ca;        ///< Permissions CA certificate (PEM).
  std::string governance;            ///< Governance document, S/MIME signed by permissions_ca.
  std::string permissions;           ///< This participant's permissions, S/MIME signed.

  /// The file names make-credentials.sh writes into @p directory for @p identity ("master",
  /// "slave" or "analyzer"): identity_ca.pem, <identity>.pem, <identity>.key, permissions_ca.pem,
  /// governance.p7s and <identity>-permissions.p7s. Sets enabled.
  static SecuritySettings FromDirectory(const std::string& directory, const std::string& identity);
};

/// Checks the credentials before Cyclone sees them, so that a bad file is refused with a message
/// naming it: every file exists and parses; the certificate was issued by the identity CA, is
/// valid now and matches the private key; the governance and permissions documents carry a valid
/// S/MIME signature of the permissions CA (a tampered or foreign document fails here).
/// @throws DdsError naming the file and what is wrong with it.
void VerifyCredentials(const SecuritySettings& s);

/// Adds the dds.sec.* properties that make Cyclone load its builtin authentication, access
/// control and cryptography plugins with these credentials to @p participant_qos.
void SetSecurityQos(const SecuritySettings& s, dds_qos_t* participant_qos);

/// Cyclone's log messages go through spdlog ("cyclone: ..."), and those about security
/// (handshakes, certificates, permissions, refused remote participants or endpoints) are counted.
/// Call once at start-up; idempotent.
void RouteCycloneLog();

/// Number of security messages Cyclone has logged since start-up (refused participants, failed
/// handshakes, access denied); safe to call from any thread.
std::uint64_t SecurityMessageCount() noexcept;

}  // namespace hapnet::dds
