// SPDX-License-Identifier: Apache-2.0
#pragma once
// JSON form of the forest and tree metadata. The writer and the reader live together so the
// two cannot drift; the reader names the file and the field in every error.
#include <string>

#include "forest.h"

namespace bt {

inline constexpr const char* kForestFile = "forest.json";
inline constexpr const char* kForestFormat = "bricktree-forest";
inline constexpr const char* kTreeFormat = "bricktree-tree";

std::string forest_meta_to_json(const ForestMeta& m);
ForestMeta forest_meta_from_json(const std::string& text, const std::string& path);

std::string tree_info_to_json(const TreeInfo& t, const ForestMeta& m);
TreeInfo tree_info_from_json(const std::string& text, const std::string& path);

}  // namespace bt
