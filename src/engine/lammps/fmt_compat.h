// LAMMPS 29Sep2021's headers include <fmt/format.h> and call
// fmt::make_args_checked, which fmt removed after version 7. Debian ships
// fmt 9 (header-only here); this forwards the old name to the new one.
// The styles never call LAMMPS's fmt-based logging: liblammps carries its
// own fmt under another namespace.
#pragma once
#define FMT_HEADER_ONLY
#include <fmt/format.h>

namespace fmt {
template <typename... Args, typename S>
inline auto make_args_checked(const S &, const Args &...args) -> decltype(fmt::make_format_args(args...))
{
  return fmt::make_format_args(args...);
}
}    // namespace fmt
