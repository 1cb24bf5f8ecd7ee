#pragma once
/// @file
/// Writing result files so that a reader never sees half of one, and finding the data files
/// (scripts, web page) of an installed or a built tree. Nothing here implements an equation of
/// Shimono, Hatta and Motoi (2013).

#include <string>

namespace hapnet::config {

/// Writes @p content to @p path atomically: to a temporary file beside it, then rename(2) over
/// @p path. A crash leaves the old file or the new one, never a part. No equation of the paper.
/// @throws std::runtime_error naming the path and the system error.
void WriteFileAtomically(const std::string& path, const std::string& content);

/// Where hapnet's data file or folder @p relative (for example "plot_modes.py" or "dashboard")
/// is, the one way every tool finds its scripts and data: `$HAPNET_DATA_DIR/<relative>` if that
/// exists; else `<exe>/../share/hapnet/<relative>` beside the running executable (an installed
/// tree, wherever it was installed or unpacked); else @p source_fallback (the source tree's
/// copy, for a build tree). "" when none exists. No equation of the paper. File-system errors
/// count as "does not exist" and never throw.
std::string DataPath(const std::string& relative, const std::string& source_fallback);

}  // namespace hapnet::config
