// The web form served at GET /: one page, no build step, no external assets. It talks to the
// same API a script would, with the token the user pastes.
#pragma once

#include <string_view>

namespace handkin::api {

std::string_view WebFormHtml();

}  // namespace handkin::api
