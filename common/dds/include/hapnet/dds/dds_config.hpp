#pragma once
/// @file
/// The "dds:" section shared by the node and analyzer configs.

#include <string>
#include <vector>

#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/dds/dds.hpp"

namespace hapnet::dds {

/// Reads a "dds:" section: domain, topic_prefix, config_file and security {enabled, directory,
/// identity, and optional per-file overrides identity_ca, identity_certificate, private_key,
/// permissions_ca, governance, permissions}. Relative paths are taken relative to
/// @p config_file's folder. The Cyclone XML must exist (checked here, with the key's position in
/// the error); the credential files are checked when the participant is created
/// (VerifyCredentials), so that --security-dir can replace a directory that does not exist
/// here. @p default_identity names the credentials when "identity" is absent.
/// Calls d.Finish().
/// @throws config::ConfigError on a bad or missing value.
DdsSettings ReadDdsSettings(config::MapReader& d, const std::string& config_file,
                            const std::string& default_identity);

/// Turns security on with the credentials of @p identity in @p directory (command-line
/// --security-dir); replaces every credential path.
/// @throws DdsError if @p directory does not exist (its files are checked by VerifyCredentials).
void EnableSecurity(DdsSettings& s, const std::string& directory, const std::string& identity);

/// The dotted keys of a "dds:" section that hold paths (for config::LoadWithBase).
std::vector<std::string> DdsPathKeys();

}  // namespace hapnet::dds
