#pragma once
// Small I/O helpers: strict number parsing, CSV splitting, whole-file read/write, and atomic
// output folders (written beside the target under a temporary name and renamed when complete).
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace vifault {

/// Splits on `sep`, trimming spaces and tabs around each field.
std::vector<std::string_view> split_fields(std::string_view line, char sep);
/// Splits on runs of whitespace.
std::vector<std::string_view> split_ws(std::string_view line);
std::string_view trim(std::string_view s);

/// Strict parsing of a whole field; throws InputError "<where>: <what>: '<field>' is not a
/// finite number" (NaN and Inf are rejected unless allow_nonfinite).
double parse_double(std::string_view field, const std::string& where, bool allow_nonfinite = false);
/// Parses a decimal time in seconds ("1403715273.262142976") exactly into nanoseconds
/// (a double would lose the nanoseconds of a Unix time stamp).
/// Every int64 nanosecond time is accepted (-9223372036.854775808 .. 9223372036.854775807 s).
long long parse_seconds_to_ns(std::string_view field, const std::string& where);
/// The inverse of parse_seconds_to_ns: "-1.500000000" for -1500000000 ns (sign, whole
/// seconds, nine decimals), exact for every int64.
std::string format_seconds(long long t_ns);
/// The shortest text that reads back as exactly `v` (std::to_chars): what every file vifault
/// writes holds for a double, and what messages quote.
std::string format_double(double v);
long long parse_int64(std::string_view field, const std::string& where);

/// Reads a whole file, which must be a regular file (a link to one is followed) of at most
/// `max_bytes`: a FIFO, a device, a socket or a folder is refused without blocking, as is a
/// larger file (InputError naming the file).
std::string read_regular_file(const std::filesystem::path& file, std::uintmax_t max_bytes);
/// The limit read_text_file and the CSV / TUM readers apply (1 GiB).
inline constexpr std::uintmax_t kMaxInputFileBytes = std::uintmax_t{1} << 30;
/// read_regular_file(file, kMaxInputFileBytes).
std::string read_text_file(const std::filesystem::path& file);

/// True for a name that stays inside the folder it is joined to: not empty, not "." or "..",
/// no '/', no control byte. Names read from an input (a data.csv's file names) must be plain.
bool is_plain_file_name(std::string_view name);
/// `s` with every control byte (and DEL) written as \n, \t, \r or \xHH: safe to print on
/// one terminal line.
std::string escape_control(std::string_view s);
/// Writes via a temporary file in the same folder and renames it into place.
void write_text_file(const std::filesystem::path& file, std::string_view content);

/// An output folder made atomically: files go into a temporary sibling folder; commit()
/// renames it to the target. If destroyed without commit() the temporary folder is removed.
/// An existing target is refused (InputError) unless `force`, in which case it is replaced on
/// commit.
class AtomicOutputDir {
 public:
  AtomicOutputDir(const std::filesystem::path& target, bool force);
  ~AtomicOutputDir();
  AtomicOutputDir(const AtomicOutputDir&) = delete;
  AtomicOutputDir& operator=(const AtomicOutputDir&) = delete;

  const std::filesystem::path& path() const { return tmp_; }  ///< where to write now
  const std::filesystem::path& target() const { return target_; }
  void commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path tmp_;
  bool force_ = false;
  bool committed_ = false;
};

}  // namespace vifault
