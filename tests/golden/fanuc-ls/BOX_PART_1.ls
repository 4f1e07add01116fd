/PROG  BOX_PART_1
/ATTR
OWNER		= MNEDITOR;
COMMENT		= "ocmg";
PROG_SIZE	= 0;
CREATE		= DATE 00-01-01  TIME 00:00:00;
MODIFIED	= DATE 00-01-01  TIME 00:00:00;
FILE_NAME	= ;
VERSION		= 0;
LINE_COUNT	= 51;
MEMORY_SIZE	= 0;
PROTECT		= READ_WRITE;
TCD:  STACK_SIZE	= 0,
      TASK_PRIORITY	= 50,
      TIME_SLICE	= 0,
      BUSY_LAMP_OFF	= 0,
      ABORT_REQUEST	= 0,
      PAUSE_REQUEST	= 0;
DEFAULT_GROUP	= 1,*,*,*,*;
CONTROL_CODE	= 00000000 00000000;
/MN
   1:  ! UTOOL[1] gun TCP: X 84.853 Y 0.000 Z 234.853 W 0.0000 P 45.0000 R 0.0000 ;
   2:  ! UFRAME[1] part at presentation 0: X 1410.267 Y 0.000 Z 836.500 W 0.0000 P 0.0000 R 0.0000 ;
   3:  ! UFRAME[2] part at presentation 1: X 1410.267 Y 0.000 Z 836.500 W 0.0000 P 0.0000 R 90.0000 ;
   4:  ! UFRAME[3] part at presentation 2: X 1410.267 Y 0.000 Z 836.500 W 0.0000 P 0.0000 R 180.0000 ;
   5:  ! UFRAME[4] part at presentation 3: X 1410.267 Y 0.000 Z 836.500 W 0.0000 P 0.0000 R -90.0000 ;
   6:  UTOOL_NUM=1 ;
   7:  ! presentation 0 ;
   8:  UFRAME_NUM=1 ;
   9:J P[1] 100% FINE ;
  10:J P[2] 100% CNT50 ;
  11:J P[3] 100% CNT50 ;
  12:J P[4] 100% CNT50 ;
  13:J P[5] 100% FINE ;
  14:L P[6] 500mm/sec CNT50 ;
  15:L P[7] 500mm/sec FINE ;
  16:L P[8] 250mm/sec CNT50 ;
  17:  ! path 0 ;
  18:L P[9] 250mm/sec CNT50 TB .00sec,DO[1]=ON ;
  19:L P[10] 250mm/sec CNT50 ;
  20:L P[11] 250mm/sec CNT50 ;
  21:L P[12] 250mm/sec CNT50 ;
  22:L P[13] 250mm/sec FINE TB .00sec,DO[1]=OFF ;
  23:L P[14] 500mm/sec CNT50 ;
  24:L P[15] 500mm/sec FINE ;
  25:J P[16] 100% CNT50 ;
  26:J P[17] 100% CNT50 ;
  27:J P[18] 100% CNT50 ;
  28:J P[19] 100% FINE ;
  29:  ! presentation 2 ;
  30:  UFRAME_NUM=3 ;
  31:J P[20] 100% FINE ;
  32:  WAIT 4.00(sec) ;
  33:J P[21] 100% CNT50 ;
  34:J P[22] 100% CNT50 ;
  35:J P[23] 100% CNT50 ;
  36:J P[24] 100% FINE ;
  37:L P[25] 500mm/sec CNT50 ;
  38:L P[26] 500mm/sec FINE ;
  39:L P[27] 250mm/sec CNT50 ;
  40:  ! path 1 ;
  41:L P[28] 250mm/sec CNT50 TB .00sec,DO[1]=ON ;
  42:L P[29] 250mm/sec CNT50 ;
  43:L P[30] 250mm/sec CNT50 ;
  44:L P[31] 250mm/sec CNT50 ;
  45:L P[32] 250mm/sec FINE TB .00sec,DO[1]=OFF ;
  46:L P[33] 500mm/sec CNT50 ;
  47:L P[34] 500mm/sec FINE ;
  48:J P[35] 100% CNT50 ;
  49:J P[36] 100% CNT50 ;
  50:J P[37] 100% CNT50 ;
  51:J P[38] 100% FINE ;
/POS
P[1]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = -1047.016 mm,	Y = 0.000 mm,	Z = 215.147 mm,
	W = 180.0000 deg,	P = 45.0000 deg,	R = 180.0000 deg,
	E1 = 0.000 deg
};
P[2]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -799.097 mm,	Y = -34.070 mm,	Z = 285.334 mm,
	W = -179.8795 deg,	P = 56.4218 deg,	R = 176.9169 deg,
	E1 = 0.000 deg
};
P[3]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -571.071 mm,	Y = -80.903 mm,	Z = 268.972 mm,
	W = -178.8886 deg,	P = 67.7435 deg,	R = 176.9879 deg,
	E1 = 0.000 deg
};
P[4]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -395.161 mm,	Y = -134.828 mm,	Z = 168.729 mm,
	W = -177.1578 deg,	P = 78.8806 deg,	R = -179.9953 deg,
	E1 = 0.000 deg
};
P[5]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -300.000 mm,	Y = -190.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[6]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -250.000 mm,	Y = -190.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[7]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -200.000 mm,	Y = -190.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[8]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -200.000 mm,	Y = -170.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[9]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -200.000 mm,	Y = -150.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[10]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -200.000 mm,	Y = -75.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[11]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -200.000 mm,	Y = 0.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[12]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -200.000 mm,	Y = 75.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[13]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -200.000 mm,	Y = 150.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[14]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -250.000 mm,	Y = 150.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[15]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -300.000 mm,	Y = 150.000 mm,	Z = 0.000 mm,
	W = 0.0000 deg,	P = 90.0000 deg,	R = 0.0000 deg,
	E1 = 0.000 deg
};
P[16]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -396.803 mm,	Y = 106.511 mm,	Z = 166.332 mm,
	W = 177.6828 deg,	P = 78.8304 deg,	R = 179.9384 deg,
	E1 = 0.000 deg
};
P[17]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -572.561 mm,	Y = 64.044 mm,	Z = 265.806 mm,
	W = 179.0762 deg,	P = 67.6522 deg,	R = -177.6430 deg,
	E1 = 0.000 deg
};
P[18]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'F U T, 0, 0, 0',
	X = -799.748 mm,	Y = 27.039 mm,	Z = 283.184 mm,
	W = 179.8846 deg,	P = 56.3579 deg,	R = -177.5656 deg,
	E1 = 0.000 deg
};
P[19]{
   GP1:
	UF : 1, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = -1047.016 mm,	Y = 0.000 mm,	Z = 215.147 mm,
	W = 180.0000 deg,	P = 45.0000 deg,	R = 180.0000 deg,
	E1 = 0.000 deg
};
P[20]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 1047.016 mm,	Y = 0.000 mm,	Z = 215.147 mm,
	W = 180.0000 deg,	P = 45.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[21]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 884.014 mm,	Y = -39.372 mm,	Z = 243.142 mm,
	W = 133.9659 deg,	P = 21.2272 deg,	R = -32.3511 deg,
	E1 = 180.000 deg
};
P[22]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 686.887 mm,	Y = -26.604 mm,	Z = 251.970 mm,
	W = 108.4591 deg,	P = -14.3231 deg,	R = -48.5052 deg,
	E1 = 180.000 deg
};
P[23]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 476.648 mm,	Y = 55.404 mm,	Z = 198.419 mm,
	W = 90.0930 deg,	P = -52.6319 deg,	R = -60.3734 deg,
	E1 = 180.000 deg
};
P[24]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 300.000 mm,	Y = 190.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[25]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 250.000 mm,	Y = 190.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[26]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 200.000 mm,	Y = 190.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[27]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 200.000 mm,	Y = 170.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[28]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 200.000 mm,	Y = 150.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[29]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 200.000 mm,	Y = 75.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[30]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 1',
	X = 200.000 mm,	Y = 0.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[31]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 1',
	X = 200.000 mm,	Y = -75.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[32]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 1',
	X = 200.000 mm,	Y = -150.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[33]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 1',
	X = 250.000 mm,	Y = -150.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[34]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 1',
	X = 300.000 mm,	Y = -150.000 mm,	Z = 50.000 mm,
	W = 0.0000 deg,	P = -90.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
P[35]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 479.187 mm,	Y = -150.942 mm,	Z = 201.008 mm,
	W = 86.8847 deg,	P = -55.3796 deg,	R = -57.2243 deg,
	E1 = 180.000 deg
};
P[36]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 690.542 mm,	Y = -130.618 mm,	Z = 257.056 mm,
	W = 105.2504 deg,	P = -17.3608 deg,	R = -46.4397 deg,
	E1 = 180.000 deg
};
P[37]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 886.146 mm,	Y = -76.183 mm,	Z = 245.427 mm,
	W = 131.0783 deg,	P = 19.6900 deg,	R = -32.1439 deg,
	E1 = 180.000 deg
};
P[38]{
   GP1:
	UF : 3, UT : 1,		CONFIG : 'N U T, 0, 0, 0',
	X = 1047.016 mm,	Y = 0.000 mm,	Z = 215.147 mm,
	W = 180.0000 deg,	P = 45.0000 deg,	R = 0.0000 deg,
	E1 = 180.000 deg
};
/END
