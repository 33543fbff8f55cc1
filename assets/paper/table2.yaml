# Johns, ICRA 2021, Table II: % success over 20 object poses per task on the real robot.
source: "Johns, ICRA 2021, Table II (real robot, 20 poses per task)"
rows:
  - method: "Visual Servoing"
    success: { bottle: 65, plate: 25, screwdriver: 20, lid: 65, hammer: 35, scoop: 55, knife: 15, plug: 5 }
  - method: "Visual Servoing + Correction"
    success: { bottle: 100, plate: 95, screwdriver: 70, lid: 100, hammer: 40, scoop: 95, knife: 10, plug: 10 }
  - method: "Filtering"
    success: { bottle: 85, plate: 25, screwdriver: 10, lid: 85, hammer: 50, scoop: 90, knife: 0, plug: 10 }
  - method: "Filtering + Correction"
    success: { bottle: 100, plate: 80, screwdriver: 60, lid: 100, hammer: 65, scoop: 100, knife: 10, plug: 45 }
