// SPDX-License-Identifier: Apache-2.0
#pragma once
// The formats module, libbt_formats.so: the code that needs OpenImageIO (EXR images, TIFF
// stacks) or HDF5, loaded with dlopen the first time a file of such a type is opened. Linked
// into every tool, those two libraries' dependency trees (about 250 shared libraries: gdcm,
// openblas, libheif, ...) cost 0.2-0.4 s before main() at every start, a third of a first frame;
// most starts read forests and write PNG, and need none of them.
#include <string>

namespace bt {
// The module's entry point `name` (extern "C", declared in core/module_api.h); throws bt::Error
// naming the module and the loader's message when it cannot be loaded, for `what` (a file).
void* module_symbol(const char* name, const std::string& what);
}  // namespace bt
