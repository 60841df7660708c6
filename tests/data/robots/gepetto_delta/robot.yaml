name_mot: ["mot1", "mot2", "mot3"]
closed_loop:
  - ["closedloop1_A", "closedloop1_B"]
  - ["closedloop2_A", "closedloop2_B"]
  - ["closedloop3_A", "closedloop3_B"]
type: ["3d", "3d", "3d"]
joint_name: ["spherical1", "spherical2", "spherical3"]
joint_type: ["SPHERICAL", "SPHERICAL", "SPHERICAL"]
