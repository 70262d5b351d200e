// SPDX-License-Identifier: GPL-3.0-or-later
// Writing an output file without losing anything (POSIX).
//
// `write_output` writes a regular file (or a new one) atomically: into a
// temporary file beside it, renamed over it once complete, so that readers
// and failures never see half a file. A character device, a pipe or a socket
// (`-o /dev/null`, `-o /dev/stdout`) is written directly: renaming over it
// would replace the device with a regular file. A directory, or anything else
// that is not a regular file, is refused. A symbolic link is followed: its
// target is replaced, the link stays.
//
// `same_file` tells whether two paths name one file, by identity (device and
// inode) when both exist and by canonical path otherwise, so that an output
// never overwrites an input or another output under another spelling.
#ifndef CGAL_VARIATIONAL_MESH_OPTIMIZATION_IO_OUTPUT_FILE_H
#define CGAL_VARIATIONAL_MESH_OPTIMIZATION_IO_OUTPUT_FILE_H

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits.h>
#include <stdexcept>
#include <string>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace CGAL {
namespace Variational_mesh_optimization {
namespace IO {

/// A problem with an input or output file; what() reads "FILE:LINE: problem"
/// (or "FILE: problem" where no line applies).
struct File_error : std::runtime_error
{
  using std::runtime_error::runtime_error;
};

namespace internal_output {

// The temporary file being written, for the signal handler: a fixed buffer
// (no allocation in the handler), empty when none is open.
struct Temporary_file_slot
{
  char path[PATH_MAX + 64] = {0};
  volatile std::sig_atomic_t active = 0;
};

inline Temporary_file_slot& temporary_file_slot()
{
  static Temporary_file_slot slot;
  return slot;
}

inline void remember_temporary_file(const std::string& path)
{
  Temporary_file_slot& slot = temporary_file_slot();
  slot.active = 0;
  std::snprintf(slot.path, sizeof slot.path, "%s", path.c_str());
  slot.active = 1;
}

inline void forget_temporary_file() { temporary_file_slot().active = 0; }

extern "C" inline void remove_temporary_file_and_reraise(int signal_number)
{
  Temporary_file_slot& slot = temporary_file_slot();
  if(slot.active) ::unlink(slot.path);
  std::signal(signal_number, SIG_DFL);
  std::raise(signal_number);
}

// The directory part of `path` ("." when it has none) and its last component.
inline void split_path(const std::string& path, std::string& directory, std::string& name)
{
  const std::size_t slash = path.find_last_of('/');
  if(slash == std::string::npos) { directory = "."; name = path; }
  else { directory = slash == 0 ? "/" : path.substr(0, slash); name = path.substr(slash + 1); }
}

inline std::string real_path(const std::string& path)
{
  char buffer[PATH_MAX];
  return ::realpath(path.c_str(), buffer) ? std::string(buffer) : std::string();
}

} // namespace internal_output

/// Installs handlers for SIGINT, SIGTERM, SIGHUP and SIGPIPE that remove the
/// temporary file `write_output` is writing, if any, then end the program as
/// the signal would have. For programs; a library leaves signals alone.
inline void remove_temporary_output_on_signals()
{
  for(int s : {SIGINT, SIGTERM, SIGHUP, SIGPIPE})
    std::signal(s, internal_output::remove_temporary_file_and_reraise);
}

/// How an output path will be written.
enum class Output_target
{
  REGULAR_FILE, ///< a new or an existing regular file: written atomically
  STREAM,       ///< a character device, pipe or socket: written directly
};

/// What `file` is as an output; throws File_error for a directory, a
/// dangling symbolic link or any other kind of file.
inline Output_target output_target(const std::string& file)
{
  if(file.empty()) throw File_error("an output file name is empty");
  struct stat st;
  if(::stat(file.c_str(), &st) != 0)
  {
    if(errno != ENOENT) throw File_error(file + ": " + std::strerror(errno));
    struct stat link;
    if(::lstat(file.c_str(), &link) == 0)
      throw File_error(file + ": a symbolic link to a file that does not exist; name the target instead");
    return Output_target::REGULAR_FILE;
  }
  if(S_ISREG(st.st_mode)) return Output_target::REGULAR_FILE;
  if(S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode) || S_ISSOCK(st.st_mode)) return Output_target::STREAM;
  if(S_ISDIR(st.st_mode)) throw File_error(file + ": is a directory; name a file to write");
  throw File_error(file + ": not a regular file, device or pipe; refusing to write it");
}

/// True if `a` and `b` name the same file: the same device and inode when
/// both exist, else the same canonical path (the canonical directory and the
/// last component), so that "out.mesh" and "./out.mesh" match before either
/// is written.
inline bool same_file(const std::string& a, const std::string& b)
{
  struct stat sa, sb;
  const bool a_exists = ::stat(a.c_str(), &sa) == 0, b_exists = ::stat(b.c_str(), &sb) == 0;
  if(a_exists && b_exists) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  if(a_exists != b_exists) return false;
  auto canonical = [](const std::string& path) {
    std::string directory, name;
    internal_output::split_path(path, directory, name);
    const std::string real = internal_output::real_path(directory);
    return real.empty() ? path : real + "/" + name;
  };
  return canonical(a) == canonical(b);
}

/// Writes `file` with `write(std::ostream&)` (binary mode; the writer may
/// use the stream as text): a regular file through a temporary file
/// "FILE.tmp.PID.N" in its folder, renamed over it when complete and
/// removed on failure (and, after `remove_temporary_output_on_signals`, on
/// an interrupt), keeping an existing file's permissions; a device, pipe or
/// socket directly. Throws File_error, or what `write` throws.
template <class Writer>
void write_output(const std::string& file, Writer&& write)
{
  if(output_target(file) == Output_target::STREAM)
  {
    std::ofstream out(file, std::ios::out | std::ios::binary);
    if(!out) throw File_error(file + ": cannot open for writing: " + std::strerror(errno));
    write(out);
    out.flush();
    if(!out) throw File_error(file + ": write failed");
    return;
  }
  // Through a symbolic link, the target is replaced and the link kept.
  struct stat existing;
  const bool exists = ::stat(file.c_str(), &existing) == 0;
  const std::string target = exists ? internal_output::real_path(file) : file;
  if(target.empty()) throw File_error(file + ": cannot resolve the path: " + std::strerror(errno));
  // A new name each try; O_EXCL never opens someone else's file, and the
  // kernel applies the umask to a new file's 0666.
  std::string tmp;
  int fd = -1;
  for(unsigned attempt = 0; fd < 0 && attempt < 100; ++attempt)
  {
    tmp = target + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(attempt);
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0666);
    if(fd < 0 && errno != EEXIST) break;
  }
  if(fd < 0) throw File_error(file + ": cannot create a temporary file beside it: " + std::strerror(errno));
  internal_output::remember_temporary_file(tmp);
  auto discard = [&]() {
    ::unlink(tmp.c_str());
    internal_output::forget_temporary_file();
  };
  const bool mode_kept = !exists || ::fchmod(fd, existing.st_mode & 07777) == 0;
  ::close(fd);
  if(!mode_kept)
  {
    discard();
    throw File_error(file + ": cannot give the temporary file the output's permissions: " + std::strerror(errno));
  }
  try
  {
    std::ofstream out(tmp, std::ios::out | std::ios::binary | std::ios::trunc);
    if(!out) throw File_error(file + ": cannot write: " + std::strerror(errno));
    write(out);
    out.flush();
    if(!out) throw File_error(file + ": write failed (is the disk full?)");
  }
  catch(...)
  {
    discard();
    throw;
  }
  if(std::rename(tmp.c_str(), target.c_str()) != 0)
  {
    const std::string why = std::strerror(errno);
    discard();
    throw File_error(file + ": cannot rename the temporary output into place: " + why);
  }
  internal_output::forget_temporary_file();
}

} // namespace IO
} // namespace Variational_mesh_optimization
} // namespace CGAL

#endif
