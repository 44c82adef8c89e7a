id: x
steps:
  - id: a
    text: "Move at 30 mm/s."
    call: {tool: finish, arguments: {status: success}}
base: &b {x: 1}
use: *b
n: [1, .5, 1e3, ~, true]
