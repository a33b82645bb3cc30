#pragma once
// `agglo keys`: the keys a case file may hold, and the tables of docs/config.md that come from
// the parameters' declarations (material_parameters(), the bond-law catalogue).
#include <iosfwd>

namespace agglo {

// Every accepted key of a case file, one per line (accepted_case_keys()).
void print_case_keys(std::ostream& out);

// The [material] part of docs/config.md, generated: one table per material table, one row per
// key with its default, unit and meaning, and the table of the bond laws.
void print_material_markdown(std::ostream& out);

}  // namespace agglo
