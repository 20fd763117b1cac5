#pragma once
/// \file
/// Plots with gnuplot, shared by `analyze`, `psd` and `simulate`: the data travels inside the
/// script (a datablock) and the image comes back on gnuplot's standard output, so the tool
/// writes the plot file itself, whole or not at all (WriteTextFile), and leaves no data files.

#include <string>

namespace covprop::cli {

/// Full path of the executable `program` on PATH, "" when there is none.
std::string FindOnPath(const std::string& program);

/// `text` single-quoted for gnuplot (a ' doubled).
std::string GnuplotQuote(const std::string& text);

/// The gnuplot datablock `$name` holding `lines` (each line ending in a newline).
std::string GnuplotDatablock(const std::string& name, const std::string& lines);

/// Runs the gnuplot at `gnuplot` on `script`, which sets a terminal but no output file, so
/// the image comes on gnuplot's standard output. True, with the image in *image, when gnuplot
/// exited with status 0 and wrote something; its messages are discarded.
bool RunGnuplot(const std::string& gnuplot, const std::string& script, std::string* image);

}  // namespace covprop::cli
