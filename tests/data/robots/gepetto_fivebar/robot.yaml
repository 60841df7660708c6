# loop closure of the five-bar (toolbox-parallel-robots convention)
name_mot: ["mot1", "mot2"]
closed_loop:
  - ["closedloop1_A", "closedloop1_B"]
type: ["6d"]
