// Small file helpers with the error policy built in: failures throw IoError naming the path
// and the OS reason. WriteFileAtomic never leaves a half-written file behind: it writes a
// temporary beside the target, fsyncs it, renames it over the target and fsyncs the folder.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace footscan {

std::string ReadFileToString(const std::filesystem::path& path);
void WriteFileAtomic(const std::filesystem::path& path, std::string_view contents);
// fsync of a folder, so a rename or create inside it is durable.
void SyncDirectory(const std::filesystem::path& dir);

}  // namespace footscan
