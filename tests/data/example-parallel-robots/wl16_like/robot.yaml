closed_loop: [['closedloop1_A', 'closedloop1_B'], ['closedloop2_A', 'closedloop2_B'], ['closedloop3_A', 'closedloop3_B'], ['closedloop4_A', 'closedloop4_B'], ['closedloop5_A', 'closedloop5_B']]
type: ['6d', '6d', '6d', '6d', '6d']
name_mot: ['motor_4', 'motor_1', 'motor_2', 'motor_3', 'motor_5', 'motor_6']
