#include "core/mesh_io.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <mutex>

#include "core/error.h"
#include "core/file_util.h"
#include "core/mesh_file_check.h"

namespace footscan {

namespace {
std::string Extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

// OpenMesh's readers and writers are singletons holding per-file state in members (the PLY
// reader's element and property lists): two threads reading PLY files at once corrupt each
// other ("Unexpected end of file", free() of an invalid pointer). Every OpenMesh IO call of
// the process goes through this lock; the parsing is a small part of a frame's work.
std::mutex& OpenMeshIoMutex() {
  static std::mutex mutex;
  return mutex;
}

void CheckExtension(const std::filesystem::path& path) {
  const std::string ext = Extension(path);
  if (ext != ".ply" && ext != ".obj" && ext != ".stl") {
    throw InvalidArgument("mesh file " + path.string() + ": unknown extension '" + ext +
                          "'; expected .ply, .obj or .stl");
  }
}
}  // namespace

TriMesh ReadMesh(const std::filesystem::path& path) {
  CheckExtension(path);
  if (!std::filesystem::exists(path)) throw IoError("cannot open mesh " + path.string() + ": no such file");
  // OpenMesh trusts the file's structure; check what it would trust first (mesh_file_check.h).
  const std::string ext = Extension(path);
  if (ext == ".ply" || ext == ".obj") {
    const std::string contents = ReadFileToString(path);
    if (ext == ".ply") CheckPlyHeader(contents, path.string());
    else CheckObjIndices(contents, path.string());
  }
  TriMesh mesh;
  OpenMesh::IO::Options options;
  options += OpenMesh::IO::Options::VertexNormal;
  options += OpenMesh::IO::Options::VertexColor;
  bool read = false;
  {
    std::lock_guard<std::mutex> lock(OpenMeshIoMutex());
    read = OpenMesh::IO::read_mesh(mesh, path.string(), options);
  }
  if (!read) {
    throw ParseError(path.string(), "", "not a readable " + Extension(path).substr(1) +
                                            " mesh (truncated, malformed or non-manifold)");
  }
  if (!options.check(OpenMesh::IO::Options::VertexNormal)) mesh.update_normals();
  else mesh.update_face_normals();
  return mesh;
}

void WriteMesh(const std::filesystem::path& path, const TriMesh& mesh,
               const MeshWriteOptions& write_options) {
  CheckExtension(path);
  OpenMesh::IO::Options options;
  const std::string ext = Extension(path);
  if (write_options.binary && ext != ".obj") options += OpenMesh::IO::Options::Binary;
  if (write_options.binary && ext == ".ply") options += OpenMesh::IO::Options::LSB;
  if (write_options.vertex_normals && ext != ".stl") options += OpenMesh::IO::Options::VertexNormal;
  if (write_options.vertex_colors && ext != ".stl") options += OpenMesh::IO::Options::VertexColor;
  // OpenMesh picks the format from the extension, so the temporary keeps it.
  const std::filesystem::path temp =
      path.parent_path() / (".tmp." + std::to_string(::getpid()) + "." + path.filename().string());
  bool written = false;
  {
    std::lock_guard<std::mutex> lock(OpenMeshIoMutex());
    written = OpenMesh::IO::write_mesh(mesh, temp.string(), options, 10);
  }
  if (!written) {
    std::filesystem::remove(temp);
    throw IoError("cannot write mesh " + path.string());
  }
  std::error_code error;
  std::filesystem::rename(temp, path, error);
  if (error) {
    std::filesystem::remove(temp);
    throw IoError("cannot rename into " + path.string() + ": " + error.message());
  }
  SyncDirectory(path.parent_path());
}

}  // namespace footscan
