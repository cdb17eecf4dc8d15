defaults:
  - elplan
  - _self_
name: lplan
