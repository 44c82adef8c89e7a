a: |
  multi
  line
b: >
  folded
c: [a, {b: c}]
