MODULE Box_Part_1
  ! Box Part-1: painting program written by ocmg 0.1.0 (14 targets)
  ! settings sha256 not recorded
  ! robot abb_irb52_7_145 (abb)
  ! tool: gun TCP at X 84.853 Y 0.000 Z 234.853 mm in the flange frame, its z axis the spray axis
  ! frames: targets in the part frame; one part frame per presentation (4), given in the robot base frame
  ! orientation: quaternion [q1, q2, q3, q4] = [w, x, y, z]; confdata [cf1, cf4, cf6, cfx]; units: mm, degrees, seconds
  ! 1 routine(s)
  PERS tooldata tGun := [TRUE,[[84.853,0.000,234.853],[0.92387953,0.00000000,0.38268343,0.00000000]],[2.50,[0,0,100],[1,0,0,0],0,0,0]];
  PERS wobjdata wPart0 := [FALSE,TRUE,"",[[1410.267,0.000,836.500],[1.00000000,0.00000000,0.00000000,0.00000000]],[[0,0,0],[1,0,0,0]]];
  PERS wobjdata wPart1 := [FALSE,TRUE,"",[[1410.267,0.000,836.500],[0.70710678,0.00000000,0.00000000,0.70710678]],[[0,0,0],[1,0,0,0]]];
  PERS wobjdata wPart2 := [FALSE,TRUE,"",[[1410.267,0.000,836.500],[0.00000000,0.00000000,0.00000000,1.00000000]],[[0,0,0],[1,0,0,0]]];
  PERS wobjdata wPart3 := [FALSE,TRUE,"",[[1410.267,0.000,836.500],[0.70710678,0.00000000,0.00000000,-0.70710678]],[[0,0,0],[1,0,0,0]]];
  VAR speeddata vPaint250 := [250.0,500,5000,1000];
  VAR speeddata vApproach := [500.0,500,5000,1000];
  VAR speeddata vAir := [1000.0,500,5000,1000];

  PROC main()
    Box_Part_1_R1;
  ENDPROC
ENDMODULE
