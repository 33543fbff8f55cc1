# Johns, ICRA 2021, Table I: target reaching on the real robot (7 objects × 5 poses).
# Per method: position error (mm) and orientation error (degrees), each as [mean, min, max]:
# min and max per object over its poses, then averaged over objects.
source: "Johns, ICRA 2021, Table I (real robot, 7 other objects, 5 poses each)"
rows:
  - { method: "Oracle", pos_mm: [0.3, 0.1, 0.7], ori_deg: [0.0, 0.0, 0.1] }
  - { method: "First Image", pos_mm: [13.9, 3.7, 25.7], ori_deg: [9.0, 1.3, 17.7] }
  - { method: "Best Image (Dropout)", pos_mm: [4.9, 2.3, 8.2], ori_deg: [6.4, 2.5, 10.7] }
  - { method: "Best Image (Predicted)", pos_mm: [13.6, 5.5, 24.9], ori_deg: [12.0, 4.6, 24.2] }
  - { method: "Visual Servoing", pos_mm: [5.7, 3.4, 8.9], ori_deg: [6.6, 3.1, 11.3] }
  - { method: "Batch (Prior)", pos_mm: [5.2, 1.9, 9.8], ori_deg: [5.8, 2.0, 10.4] }
  - { method: "Batch (Dropout)", pos_mm: [7.5, 2.9, 12.7], ori_deg: [5.9, 1.2, 12.1] }
  - { method: "Batch (Predicted)", pos_mm: [5.8, 2.3, 10.2], ori_deg: [6.4, 2.2, 11.3] }
  - { method: "Filtering (Prior)", pos_mm: [5.2, 1.9, 9.5], ori_deg: [5.7, 1.8, 10.6] }
  - { method: "Filtering (Dropout)", pos_mm: [7.6, 3.1, 12.5], ori_deg: [6.2, 1.7, 12.7] }
  - { method: "Filtering (Predicted)", pos_mm: [5.8, 2.5, 11.0], ori_deg: [6.9, 2.3, 12.8] }
