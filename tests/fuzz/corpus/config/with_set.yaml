implicit_function:
  type: grid
renderer:
  white_background: true
%%set
training.lr=0.5
a.b=3
data.background=[1,1,1]
