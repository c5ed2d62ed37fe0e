// Output files appear whole or not at all: written to a temporary file in the
// same directory, flushed, then renamed over the target.
//
// What the target is decides how it is written:
// - a regular file, or nothing: the temporary file beside it is renamed over it. An existing
//   file keeps its mode (and, where permitted, its owner); a new one gets 0666 less the umask.
// - a symbolic link: the chain is followed and the file it ends at is replaced as above (the
//   links stay links). Links through /proc (/dev/stdout, /dev/fd/N) are written in place.
// - a character device or a FIFO: written in place, never replaced. Opening a FIFO blocks
//   until a reader opens it, as `cat > fifo` does.
// - a directory, block device or socket: refused.
// Temporary files are named ".<target>.kestrel-tmp.<pid>.<random>". SIGINT, SIGTERM and SIGHUP
// (where their action is the default) remove those of the running process before it dies, and
// the first write into a directory removes those left there by dead processes.
#pragma once

#include <filesystem>
#include <string_view>

namespace kestrel::io {

// Throws std::runtime_error naming the path on any failure; the target is then untouched.
void write_file_atomically(const std::filesystem::path& path, std::string_view contents);

// Reads a whole file; throws std::runtime_error("<path>: cannot open ...") on failure.
std::string read_file(const std::filesystem::path& path);

// True when `name` (a file name, no directory) has the form of Kestrel's temporary files.
bool is_kestrel_temporary_name(std::string_view name);

// Removes, from `directory`, Kestrel temporary files whose writer process is gone and that are
// older than this process; returns how many. Errors are ignored (the files are only litter).
int remove_stale_temporaries(const std::filesystem::path& directory);

}  // namespace kestrel::io
